"""The chaos indicator (simulation.lyapunov; gyrowave.solvers.chaos, docs/theory.md §15).

The finite-time Lyapunov exponent from the tangent carried through the exprk4 solve:
- in a linear damped case it is negative and equals the growth rate of the exact flow of the
  linearised equations (the matrix exponential of their Jacobian, an independent
  computation) over the same window, and it converges to the largest real part of their
  eigenvalues as the horizon grows;
- in a chaotic cell of the roll model it is positive and equals the rate at which two nearby
  simulations part;
- the tuner takes no gradient step from a start the indicator marks chaotic, and says so.
"""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from conftest import SHORT_RUN

from gyrowave import edge
from gyrowave.config import load_config
from gyrowave.physics.model import initial_state, resolve, vector_field
from gyrowave.solvers import chaos, expint
from gyrowave.solvers.batch import broadcast_params
from gyrowave.solvers.status import REGIME_CHAOTIC

DT = 0.05
# a chaotic cell of the roll model on the paper grid (26 vs 52 substeps: its mean power
# differs by more than 1 %): omega 5.01 rad/s, B_g 0.1 N m s, 40 000 rpm
CHAOTIC = {"auv.roll": True, "wave.omega": 5.011428571428572, "pto.damping": 0.1,
           "flywheel.spin_rpm": 40000.0}


def _exponents(cfg, table, substeps, duration, windows, eps=None):
    """The exponent [1/s] of one cell over [t_w, duration] for each t_w of ``windows`` (one
    compiled call, a lane per window; the window start is traced), and with ``eps`` the
    series of a second lane started eps [rad/s] off in pitch rate."""
    sp = edge.system_params(cfg)
    n = len(windows)
    n_out = int(round(duration / DT)) + 1

    def one(c, t_w, e):
        mp = resolve(c, table)
        ws = jnp.ceil(t_w / DT - 1e-9).astype(int)
        w, ys = expint.integrate(mp, DT, substeps, n_out, ws, keep_series=eps is not None,
                                 marks=(t_w,), y_init=initial_state(mp).at[1].add(e),
                                 lyapunov=True)
        return chaos.metrics(w["chaos"], 0.0, 0.0, DT)["lyapunov"], ys

    offsets = np.zeros(n) if eps is None else np.asarray([0.0, eps])
    with jax.enable_x64(True):
        lam, ys = jax.jit(jax.vmap(one))(broadcast_params(sp, {}, n=n),
                                         jnp.asarray(windows, float), jnp.asarray(offsets))
    return np.asarray(lam), (None if ys is None else np.asarray(ys)), resolve(sp, table)


def test_linear_damped_exponent_is_the_linearised_flows_and_converges(table):
    """A 0.1 mm wave at the headline case (omega 4.76 rad/s, B_g 0.3 N m s, 30 000 rpm):
    the motion is linear, so the tangent obeys the linearised equations y' = A y exactly;
    the exponent over each window equals log|e^{A T} v0| - log|e^{A t_w} v0| over T - t_w
    (scipy's expm of the Jacobian of the vector field), is negative, and its distance from
    max Re eig(A) = -0.1996 1/s shrinks as the window grows (25 to 150 s)."""
    cfg = load_config(overrides={"wave.amplitude": 1e-4})
    windows = [175.0, 150.0, 100.0, 50.0]
    lam, _, mp = _exponents(cfg, table, 3, 200.0, windows)
    slots = list(chaos.dynamic_slots(mp))
    with jax.enable_x64(True):
        jac = np.asarray(jax.jacfwd(lambda y: vector_field(100.0, y, mp))(initial_state(mp)))
    a = jac[np.ix_(slots, slots)]
    v0 = np.ones(len(slots)) / np.sqrt(len(slots))  # the indicator's start tangent

    def log_norm(t):
        return np.log(np.linalg.norm(scipy.linalg.expm(a * t) @ v0))

    exact = [(log_norm(200.0) - log_norm(t)) / (200.0 - t) for t in windows]
    np.testing.assert_allclose(lam, exact, rtol=0, atol=1e-6)
    top = np.max(np.linalg.eigvals(a).real)
    assert top < 0 and np.all(lam < 0)
    err = np.abs(lam - top)
    assert np.all(np.diff(err) < 0), err  # 25, 50, 100, 150 s: closer every time
    assert err[-1] < 1e-3 and np.all(err * (200.0 - np.asarray(windows)) < 0.3)


def test_chaotic_exponent_is_the_rate_nearby_runs_part(table):
    """In a chaotic roll cell (26 substeps) the exponent over [10, 40] s is positive and
    within 10 % of the rate at which a run started 1e-12 rad/s off in pitch rate parts from
    it, log(d(40) / d(10)) / 30 s (the separation stays below 1e-6: still linear)."""
    cfg = load_config(overrides=CHAOTIC)
    lam, ys, mp = _exponents(cfg, table, 26, 40.0, [10.0, 10.0], eps=1e-12)
    slots = list(chaos.dynamic_slots(mp))
    d = np.linalg.norm((ys[1] - ys[0])[:, slots], axis=1)
    i10, i40 = int(10.0 / DT), int(40.0 / DT)
    rate = np.log(d[i40] / d[i10]) / 30.0
    assert d[i40] < 1e-6 and d[i40] > 10 * d[i10]
    assert lam[0] > chaos.CHAOTIC_EXPONENT
    assert lam[0] == pytest.approx(rate, rel=0.1)


@pytest.mark.long
def test_tuner_takes_no_step_from_a_chaotic_start(tmp_path):
    """With simulation.lyapunov the tuner judges its start: in the chaotic roll cell it
    takes no gradient step (stop 'chaotic start', untrustworthy, 0 iterations), warns, and
    the record says so (the flag and the reason)."""
    import h5py

    import gyrowave

    over = {**CHAOTIC, "simulation.lyapunov": True, "simulation.substeps": 26,
            "simulation.duration": 40.0, "simulation.average_from": 10.0,
            "tune.iterations": 3}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = gyrowave.tune(overrides=over, tune={"pto.damping": (0.05, 0.2)}, progress=False)
    assert r.chaotic and not r.trustworthy and r.iterations == 0
    assert "chaotic start" in r.stop_reason and "chaotic" in r.reason
    assert r["pto.damping"] == pytest.approx(0.1)  # where it started
    assert any("chaotic" in str(w.message) for w in caught)
    assert "CHAOTIC" in r.summary_line()
    r.to_hdf5(tmp_path / "tune.h5")
    with h5py.File(tmp_path / "tune.h5") as f:
        assert bool(f.attrs["chaotic"]) and "chaotic" in str(f.attrs["reason"])


def test_regime_criteria():
    """The documented criteria, on their edges (numpy)."""
    code = chaos.regime(np.array([0.03, 0.03, 0.01, -0.2, -0.2, np.nan]),
                        np.array([0.06, 0.04, 0.9, 0.0, 0.0, 0.0]),
                        np.array([0.5, 0.5, 0.5, 0.05, 0.05, 0.05]),
                        np.array([0.0, 0.0, 0.0, 5e-4, 2e-3, 0.0]), xp=np)
    np.testing.assert_array_equal(code[:5], [REGIME_CHAOTIC, 1, 1, 0, 1])
    assert np.isnan(code[5])


def test_cube_carries_regime_and_the_map_draws_it(regime_cube, tmp_path):
    """A cube swept with simulation.lyapunov holds lyapunov [1/s] and regime (int8, its
    codes as attributes like the status's), the summary counts the regimes, and
    `gyrowave plot regimes` draws the map; a cube without the indicator is refused."""
    import json

    import h5py

    import gyrowave
    from gyrowave.config import ConfigError
    from gyrowave.plots import regimes
    from gyrowave.solvers.status import REGIME_TEXT

    out = regime_cube
    with h5py.File(out) as f:
        assert f["regime"].dtype == np.int8 and f["lyapunov"].attrs["units"] == "1/s"
        codes = json.loads(f["regime"].attrs["codes"])
        assert codes == {str(k): v for k, v in REGIME_TEXT.items()}
        assert set(np.unique(f["regime"][()])) <= {0, 1, 2}
    assert any("regime" in n for n in gyrowave.summary(out).notes)
    assert len(regimes([out]).axes) == 2  # the two spin planes
    plain = tmp_path / "plain.h5"
    gyrowave.sweep(axes={"wave.omega": [3.0, 4.76], "pto.damping": [0.3, 3.0]}, out=plain,
                   overrides=SHORT_RUN, progress=False)
    with h5py.File(plain) as f:
        assert "regime" not in f and "solver_lyapunov" not in f.attrs
    with pytest.raises(ConfigError, match="simulation.lyapunov"):
        regimes([plain])


def test_indicator_needs_exprk4_and_a_regular_wave():
    from gyrowave.config import ConfigError

    for over in ({"simulation.solver": "tsit5"},
                 {"wave.spectrum": "jonswap", "simulation.radiation": "state-space",
                  "wave.significant_height": 0.2, "wave.peak_period": 1.5, "wave.gamma": 3.3}):
        with pytest.raises(ConfigError, match="simulation.lyapunov"):
            edge.solver_settings(load_config(overrides={"simulation.lyapunov": True, **over}))


@pytest.mark.grid
def test_roll_grid_chaotic_cells_are_marked(tmp_path):
    """The paper grid with free roll (benchmarks/paper_grid.toml, ~15 min on 2 cores):
    every cell above 1 mW whose mean power differs by more than 1 % between 26 and 52
    substeps (756 of them) is marked chaotic at 26 substeps; none inside the model is."""
    from pathlib import Path

    import gyrowave
    from gyrowave.study import cube

    grid = Path(__file__).parents[1] / "benchmarks" / "paper_grid.toml"
    a, b = tmp_path / "roll26.h5", tmp_path / "roll52.h5"
    gyrowave.sweep(grid, out=a, overrides={"auv.roll": True, "simulation.substeps": 26,
                                           "simulation.lyapunov": True}, progress=False)
    gyrowave.sweep(grid, out=b, overrides={"auv.roll": True, "simulation.substeps": 52},
                   progress=False)
    da, db = cube.read(a)["data"], cube.read(b)["data"]
    p26, p52 = da["mean_power"], db["mean_power"]
    sensitive = (np.abs(p26 - p52) > 0.01 * np.abs(p52)) & (p52 > 1e-3)
    assert sensitive.sum() > 700
    assert np.all(da["regime"][sensitive] == REGIME_CHAOTIC)
    assert not np.any((da["regime"] == REGIME_CHAOTIC) & (da["status"] == 0))
