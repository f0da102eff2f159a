"""Losses and net power (docs/theory.md, "Losses and net power").

Gimbal friction closes the energy audit with its own quadrature (the trajectory's audit and
the vector field's pointwise identity); net <= electrical <= gross with every loss on; each
loss switched off gives the lossless result bit for bit; the copper loss against the
trapezoid of I^2 R over a run's precession-rate series; the spin motor's holding power
against its closed form. Two compiled batches of 8 lanes (40 s runs) serve every test.
"""

import dataclasses
import math

import jax
import numpy as np
import pytest

from gyrowave.config import ConfigError, load_config
from gyrowave.edge import solver_settings, system_params, with_friction
from gyrowave.physics.model import (
    friction_slot,
    initial_state,
    mechanical_energy,
    resolve,
    vector_field,
)
from gyrowave.solvers.batch import broadcast_params, solve_batch
from gyrowave.solvers.solve import AUDIT_LIMIT, METRICS, STATUS_OK, window_times

SHORT = ["simulation.duration=40.0", "simulation.average_from=20.0", "simulation.ramp=5.0",
         "flywheel.spin_rpm=40000"]
OMEGA = 40000.0 * 2 * math.pi / 60  # [rad/s]
# one lane per case: (name, SystemParams field values); the others stay ideal
ALL_ON = dict(friction_viscous=0.05, friction_coulomb=0.02, gear_ratio=10.0,
              torque_constant=0.05, winding_resistance=0.1, bearing_torque=1e-4,
              bearing_viscous=1e-8, windage=1e-12, motor_efficiency=0.8)
CASES = [
    ("off", {}),
    ("viscous", dict(friction_viscous=0.05)),
    ("coulomb", dict(friction_coulomb=0.02)),
    ("all", ALL_ON),
    ("all but friction", {k: v for k, v in ALL_ON.items() if not k.startswith("friction")}),
    ("holding", dict(bearing_torque=1e-4, bearing_viscous=1e-8, windage=1e-12)),
    ("efficiency", dict(pto_efficiency=0.9)),
    ("reactive", dict(motor_efficiency=0.8)),
]
LANE = {name: i for i, (name, _) in enumerate(CASES)}


@pytest.fixture(scope="module")
def setup(table):
    cfg = load_config(None, SHORT)
    return cfg, system_params(cfg), solver_settings(cfg), table


@pytest.fixture(scope="module")
def lossless(setup):
    _, base, settings, table = setup
    assert not base.friction  # no friction key set: the lossless structure
    return solve_batch(broadcast_params(base, {}, n=8), table, settings)


@pytest.fixture(scope="module")
def lossy(setup):
    _, base, settings, table = setup
    fields = sorted({k for _, kv in CASES for k in kv})
    values = {k: np.array([kv.get(k, getattr(base, k)) for _, kv in CASES], float)
              for k in fields}
    cells = broadcast_params(dataclasses.replace(base, friction=True, reactive_loss=True),
                             values)
    return solve_batch(cells, table, settings, with_series=True)


def _row(out, lane):
    return {k: out[k][lane] for k in METRICS}


def test_audit_closes_with_friction(lossy):
    """The trajectory's energy audit dE = W - D - E_pto - E_f + G closes to the integration
    error with friction on (the friction's dissipation is a tenth of the harvest or more:
    left out, the audit would fail by that much)."""
    for name in ("viscous", "coulomb", "all"):
        i = LANE[name]
        assert lossy["status"][i] == STATUS_OK
        assert abs(lossy["integration_error"][i]) < AUDIT_LIMIT / 10
        assert lossy["friction_power"][i] > 0.02 * lossy["mean_power"][i]


def test_pointwise_energy_identity(setup):
    """d/dt E along the vector field equals W' - D' - P - P_f + G' at random states."""
    _, base, _, table = setup
    sp = dataclasses.replace(base, friction_viscous=0.05, friction_coulomb=0.02,
                             friction_width=0.3, friction=True)
    mp = resolve(sp, table)
    k = friction_slot(mp)
    rng = np.random.default_rng(3)
    with jax.enable_x64(True):
        for _ in range(5):
            y = np.asarray(initial_state(mp)) + rng.normal(size=k + 1)
            t = float(rng.uniform(0, 30))
            f = vector_field(t, y, mp)
            _, de = jax.jvp(lambda z: mechanical_energy(z, mp), (y,), (f,))
            rhs = f[4] - f[5] - f[6] - f[k] + f[8]
            assert f[k] > 0  # friction only dissipates
            np.testing.assert_allclose(float(de), float(rhs), rtol=1e-12,
                                       atol=1e-12 * float(abs(f[6]) + abs(f[4])))


def test_net_below_electrical_below_gross(lossy):
    for i in range(len(CASES)):
        r = _row(lossy, i)
        assert r["net_power"] <= r["electrical_power"] <= r["mean_power"]
    r = _row(lossy, LANE["all"])
    assert r["net_power"] < r["electrical_power"] < r["mean_power"]


def test_each_loss_off_is_lossless_bit_for_bit(lossless, lossy):
    """The friction structure with zero friction, the generator and the spin motor leave
    the motion and every lossless metric exactly as they were; switched off, electrical is
    the gross power and the spin motor costs exactly 0."""
    lossless_metrics = [k for k in METRICS if k not in ("friction_power",)]
    for name in ("off", "all but friction", "holding", "efficiency", "reactive"):
        i = LANE[name]
        for k in ("mean_power", "rms_power", "integration_error", "drive_power_rms",
                  "precession_max", "wave_work"):
            assert lossy[k][i] == lossless[k][0], (name, k)
    off = LANE["off"]
    for k in lossless_metrics:
        np.testing.assert_array_equal(lossy[k][off], lossless[k][0], err_msg=k)
    assert lossy["friction_power"][off] == 0.0
    for name in ("off", "holding", "reactive"):  # generator ideal
        assert lossy["electrical_power"][LANE[name]] == lossy["mean_power"][LANE[name]]
    for name in ("off", "efficiency"):  # spin motor ideal
        assert lossy["spin_motor_power"][LANE[name]] == 0.0
    np.testing.assert_array_equal(lossless["net_power"], lossless["mean_power"])
    np.testing.assert_array_equal(lossless["electrical_power"], lossless["mean_power"])
    np.testing.assert_array_equal(lossless["spin_motor_power"], 0.0)


def test_copper_loss_against_the_series(setup, lossy):
    """Mean R I^2, I = B_g beta_dot / (N k_t), by the trapezoid over the run's output
    samples of the window, against the metric taken from the PTO power's quadrature: they
    agree to the trapezoid's sampling error (measured: the same trapezoid of B_g beta_dot^2
    against mean_power bounds it)."""
    cfg, base, settings, _ = setup
    i = LANE["all but friction"]
    r = ALL_ON["winding_resistance"]
    current = base.pto_damping * lossy["ys"][i, :, 3] / (ALL_ON["gear_ratio"]
                                                       * ALL_ON["torque_constant"])
    t_w, _, _ = (float(v) for v in window_times(base.omega, settings.duration,
                                                 settings.average_from))
    ts = settings.ts
    inside = ts >= t_w - 1e-9
    span = ts[inside][-1] - ts[inside][0]
    trap = np.trapezoid(r * current[inside] ** 2, ts[inside]) / span
    power = np.trapezoid(base.pto_damping * lossy["ys"][i, inside, 3] ** 2, ts[inside]) / span
    sampling = abs(power / lossy["mean_power"][i] - 1)
    assert sampling < 2e-3
    assert abs(trap / lossy["copper_loss"][i] - 1) <= 1.01 * sampling + 1e-12
    # and the electrical power is gross less that loss
    assert lossy["electrical_power"][i] == lossy["mean_power"][i] - lossy["copper_loss"][i]


def test_spin_motor_holding_power_analytic(lossy):
    """eta_m = 1: exactly (tau_c + c_v omega + k_w omega^2) omega; eta_m = 0.8 on the
    exchange alone: 0.2 mean |P_drive|, at most 0.2 x the rms drive power."""
    got = lossy["spin_motor_power"][LANE["holding"]]
    want = (1e-4 + 1e-8 * OMEGA + 1e-12 * OMEGA**2) * OMEGA
    assert got == pytest.approx(want, rel=1e-14)
    i = LANE["reactive"]
    reactive = lossy["spin_motor_power"][i]
    assert 0 < reactive <= 0.2 * lossy["drive_power_rms"][i] * (1 + 1e-12)
    # a sinusoid-like exchange: mean |P| is near 2 sqrt(2) / pi of its rms
    assert reactive / (0.2 * lossy["drive_power_rms"][i]) > 0.5


def test_generator_models_exclusive():
    with pytest.raises(ConfigError, match="pto.efficiency"):
        system_params(load_config(None, ["pto.efficiency=0.9", "pto.winding_resistance=0.1"]))
    with pytest.raises(ConfigError, match="pto.efficiency"):
        load_config(None, ["pto.efficiency=0"])


def test_friction_structure_from_keys_and_axes():
    cfg = load_config(None, ["pto.friction_coulomb=0.01"])
    assert system_params(cfg).friction
    base = system_params(load_config())
    assert not base.friction
    assert with_friction(base, {"pto.friction_viscous": [0.0, 0.1]}).friction
    assert not with_friction(base, {"pto.friction_viscous": [0.0]}).friction
    assert with_friction(base, {"flywheel.motor_efficiency": [1.0, 0.9]}).reactive_loss
    assert not base.reactive_loss
    assert system_params(load_config(None, ["flywheel.motor_efficiency=0.9"])).reactive_loss


def test_net_power_objective_moves_the_spin_off_its_bound():
    """``tune --objective net_power`` over the spin alone (the headline case, B_g 0.3 N m s,
    5 000 to 20 000 rpm, where the gross power still rises with the spin): without losses
    the optimum is the upper bound; with windage (k_w omega^3 to hold the spin) it moves
    inside, where the net power's derivative vanishes, and the net power there is the
    gross less the closed-form holding power."""
    from gyrowave.tuning import tune

    short = ["simulation.duration=20.0", "simulation.average_from=10.0",
             "simulation.ramp=5.0", "flywheel.spin_rpm=10000"]
    kw = 5e-11  # [N m s^2]
    found = {}
    for name, extra in (("ideal", []), ("windage", [f"flywheel.windage={kw!r}"])):
        r = tune(load_config(None, short + extra), tune=["flywheel.spin_rpm=5000:20000"],
                 objective="net_power", settings={"iterations": 40}, progress=False)
        assert r.converged and r.trustworthy, (name, r.reason)
        found[name] = r
    ideal, charged = found["ideal"], found["windage"]
    assert ideal.stop_reason == "bound" and ideal.values["flywheel.spin_rpm"] == 20000.0
    assert ideal.objective == ideal.mean_power  # no losses: net is the gross power
    rpm = charged.values["flywheel.spin_rpm"]
    assert charged.stop_reason == "converged" and 5000 * 1.05 < rpm < 20000 * 0.97
    w = rpm * 2 * math.pi / 60
    assert charged.objective == pytest.approx(charged.mean_power - kw * w**3, rel=1e-9)


def test_cli_objectives_are_the_tuners():
    import argparse

    from gyrowave.cli import build_parser
    from gyrowave.tuning.spec import OBJECTIVES

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    opt = next(a for a in sub.choices["tune"]._actions if a.dest == "objective")
    assert tuple(opt.choices) == OBJECTIVES


def test_friction_refused_with_the_first_order_form():
    cfg = load_config(None, ["simulation.coupling=literal", "pto.inertia=0.0034",
                             "pto.friction_viscous=0.1"])
    with pytest.raises(ConfigError, match="second-order precession"):
        system_params(cfg)
