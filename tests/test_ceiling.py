"""The device's ceiling (gyrowave.study.ceiling, issue 19): the share of the absorption limit
that tuning B_g, the spin and the PTO spring together reaches.

Oracles: the linear absorber in closed form (physics.analytic: the impedance match takes
|F5|^2 / (8 B55) exactly) against the model's own linearisation (physics.steady, Cramer's
rule on the coupled equations); the absorption limit itself (no share above 1 beyond the
window's ripple); gyrowave.simulate at a tuned point (the record's share is the plain
solve's).
"""

from __future__ import annotations

import numpy as np
import pytest

import gyrowave
from gyrowave.cli import main
from gyrowave.config import ConfigError, load_config
from gyrowave.physics.analytic import gyro_linear_response, impedance_match
from gyrowave.study import ceiling as ce

# the proof's case: Table I's device, the small-amplitude end of the curve, short runs
SMALL = 0.0001  # [m]: the precession at the match stays below 0.08 rad at all three
SHORT = ["simulation.duration=60", "simulation.average_from=30", "simulation.ramp=10"]


def _coefficients(table, cfg, w):
    a55, b55, f5, _ = (float(v) for v in table.at(w, np))
    return dict(m=cfg.auv.pitch_inertia + a55, c55=cfg.auv.pitch_restoring, b55=b55, f5=f5,
                j=cfg.flywheel.transverse_inertia + cfg.pto.inertia)


@pytest.mark.parametrize("w, k", [(4.0, 0.0), (4.76, 0.05), (5.7, 0.1)])
def test_the_linear_match_takes_the_limit_and_agrees_with_the_models_linearisation(
        table, w, k):
    """At the impedance match the closed-form absorber takes the limit (to round-off), any
    step away from it takes less, and its precession and pitch amplitudes are those of the
    model's own linear steady state (physics.steady) at the same cell."""
    from gyrowave.edge import system_params
    from gyrowave.physics.model import resolve
    from gyrowave.physics.steady import linear_steady_amplitudes

    cfg = load_config()
    c = _coefficients(table, cfg, w)
    h, bg = impedance_match(w, c["m"], c["c55"], c["b55"], c["j"], k)
    at = gyro_linear_response(w, c["m"], c["c55"], c["b55"], 0.001 * c["f5"], c["j"], k, h, bg)
    assert at["power"] == pytest.approx(at["limit"], rel=1e-12)
    for dh, db in ((1.02, 1), (0.98, 1), (1, 1.05), (1, 0.95)):
        off = gyro_linear_response(w, c["m"], c["c55"], c["b55"], 0.001 * c["f5"], c["j"], k,
                                   h * dh, bg * db)
        assert off["power"] < at["power"]
    rpm = h / (cfg.flywheel.spin_inertia * ce.RPM)
    run = cfg.replace(**{"wave.omega": w, "wave.amplitude": 0.001, "pto.damping": float(bg),
                         "flywheel.spin_rpm": float(rpm), "pto.restoring_law": "linear",
                         "pto.restoring_coefficient": k})
    phi, x = (complex(v) for v in linear_steady_amplitudes(resolve(system_params(run), table)))
    assert abs(x) == pytest.approx(at["precession"], rel=1e-9)
    assert abs(phi) == pytest.approx(at["pitch"], rel=1e-9)


def test_what_saturates_a_point():
    s = ce.saturation
    assert s(0.99, 40000, 40000, 1.5, 1.5, 0.0, 0.17) == "none"
    assert s(0.5, 6000, 40000, 0.5, 1.5, 0.0, 0.17) == "precession amplitude"
    assert s(0.2, 40000, 40000, 1.49, 1.5, 0.0, 0.17) == "spin bound, gimbal range"
    assert s(0.2, 9000, 40000, 1.0, 1.5, 0.169, 0.17) == "hull angle"


def test_bad_input_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match="gimbal_range"):
        ce.ceiling(None, SHORT, gimbal_range=2.0)
    with pytest.raises(ConfigError, match="simulation.coupling"):
        ce.ceiling(None, [*SHORT, "simulation.coupling='published'"])
    with pytest.raises(ConfigError, match="wave.amplitude"):
        ce.ceiling(None, SHORT, amplitudes=(0.3,))
    with pytest.raises(ConfigError, match="pto.restoring_coefficient"):
        ce.ceiling(None, SHORT, bounds={"pto.damping": (1e-3, 1.0),
                                        "flywheel.spin_rpm": (1000.0, 40000.0)})


@pytest.fixture(scope="module")
def linear_end(table):
    """The ceiling at the three default frequencies at the curve's small-amplitude end."""
    return ce.ceiling(None, SHORT, amplitudes=(SMALL,), table=table)


def test_three_keys_reach_the_limit_in_the_linear_regime(linear_end):
    """Issue 19's proof: >= 98 % of |F5|^2 / (8 B55) at each of the three frequencies, and
    not above it beyond the finite window's ripple (0.5 %); a result inside the model,
    trustworthy, nothing saturating it."""
    d = linear_end.data
    assert list(linear_end.omegas) == list(ce.DEFAULT_OMEGAS)
    share = d["share"][:, 0]
    assert np.all(share >= ce.LINEAR_SHARE), share
    assert np.all(share <= 1.005), share
    assert np.all(d["trustworthy"]) and not np.any(d["outside_model"])
    assert np.all(d["saturated_by"] == "none")
    assert np.all(d["precession_excursion"] < 0.1)  # small waves indeed
    # the linear theory under the same limits reaches it too (its grid's resolution aside)
    assert np.all(d["linear_share"] > 0.95)


def test_a_tuned_point_is_the_plain_solves(linear_end, tmp_path):
    """The record's share at a tuned point is gyrowave.simulate's there; the record reads
    back as written; the figure is drawn from it."""
    d = linear_end.data
    cfg = linear_end.config.replace(**{
        "wave.omega": float(linear_end.omegas[1]), "wave.amplitude": SMALL,
        **{k: float(d[k][1, 0]) for k in (ce.DAMPING, ce.SPIN, ce.SPRING)}})
    s = gyrowave.simulate(cfg).summary
    assert s["mean_power"] / s["power_bound"] == pytest.approx(d["share"][1, 0], rel=1e-9)
    path = tmp_path / "ceiling.h5"
    linear_end.to_hdf5(path)
    back = ce.read(path)
    assert np.array_equal(back.data["share"], d["share"])
    assert list(back.data["saturated_by"].ravel()) == list(d["saturated_by"].ravel())
    png = tmp_path / "ceiling.png"
    assert main(["plot", "ceiling", str(path), "--out", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_the_command_refuses_bad_input(tmp_path, capsys):
    assert main(["ceiling", "--gimbal-range", "3", "--out", str(tmp_path / "x.h5")]) == 2
    assert "gimbal_range" in capsys.readouterr().err
    assert not (tmp_path / "x.h5").exists()


# docs/theory.md section 5, "The device's ceiling" (120 s runs): the share [%] at 0.1 m
DOCUMENTED_AT_0_1_M = {4.0: "11.2", 4.76: "28.3", 5.7: "45.6"}
DOC_RUNS = ["simulation.duration=120", "simulation.average_from=60", "simulation.ramp=20"]


@pytest.mark.slow
@pytest.mark.grid  # 36 points x 4 starts, 7 to 11 min on 2 cores: run with -m grid
def test_the_whole_curve(table):
    """The curve docs/theory.md quotes: never above the limit beyond
    the ripple, the whole limit at 0.1 mm, inside the model everywhere, the documented shares
    in the paper's 0.1 m waves and what saturates them there (the precession, not the spin
    bound or the hull angle)."""
    r = ce.ceiling(None, DOC_RUNS, table=table)
    share, d = r.data["share"], r.data
    assert np.all(share <= 1.005)
    assert np.all(share[:, 0] >= 0.9999)
    assert not np.any(d["outside_model"]) and np.all(d["limits_met"])
    j = list(r.amplitudes).index(0.1)
    for i, w in enumerate(r.omegas):
        text = DOCUMENTED_AT_0_1_M[float(w)]
        assert 100 * share[i, j] == pytest.approx(float(text), abs=0.05 + 1e-9), w
        assert d["saturated_by"][i, j] in ("precession amplitude", "gimbal range")
    assert not np.any(d["spin_at_bound"]) and not np.any(d["hull_active"])
