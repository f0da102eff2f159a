"""The status codes stored with every result, and their words (no JAX: summaries, cubes
and reports read them without loading the solvers)."""

import json

STATUS_OK = 0
STATUS_SOLVER_FAILED = 1
STATUS_NON_FINITE = 2
STATUS_MAX_STEPS = 3
STATUS_INACCURATE = 4
# A trajectory that integrated well but lies outside the model
# (:func:`gyrowave.solvers.solve.outside_model`): its metrics are kept (so a user sees
# how far outside), its status marks them; maps, best cells, summaries and the tuner take
# only STATUS_OK cells as results.
STATUS_OUTSIDE_MODEL = 5
STATUS_TEXT = {STATUS_OK: "ok", STATUS_SOLVER_FAILED: "solver failure",
               STATUS_NON_FINITE: "non-finite result", STATUS_MAX_STEPS: "max steps reached",
               STATUS_INACCURATE: "inaccurate (energy audit)",
               STATUS_OUTSIDE_MODEL: "outside the model"}
# The statuses whose metrics (and series) are stored; every other one has NaN metrics.
STORED_STATUSES = (STATUS_OK, STATUS_OUTSIDE_MODEL)

# The regime of a trajectory (``simulation.lyapunov``: :mod:`gyrowave.solvers.chaos`,
# docs/theory.md section 15), stored as an integer code like the status; REGIME_UNDEFINED
# where no regime was judged (a failed or not computed cell).
REGIME_UNDEFINED = -1
REGIME_LINEAR = 0
REGIME_NONLINEAR = 1
REGIME_CHAOTIC = 2
REGIME_TEXT = {REGIME_UNDEFINED: "undefined", REGIME_LINEAR: "linear",
               REGIME_NONLINEAR: "nonlinear periodic", REGIME_CHAOTIC: "chaotic"}
REGIME_CODES_JSON = json.dumps({str(k): v for k, v in REGIME_TEXT.items()})
# The chaos indicator's metrics (after METRICS, only with simulation.lyapunov) and units
CHAOS_METRICS = ("lyapunov", "regime", "precession_nonlinear_share",
                 "precession_aperiodic_share")
CHAOS_UNITS = {"lyapunov": "1/s", "regime": "1", "precession_nonlinear_share": "1",
               "precession_aperiodic_share": "1"}


def regime_code(value) -> int:
    """The stored integer regime code of a float one (NaN: REGIME_UNDEFINED)."""
    return REGIME_UNDEFINED if value != value else int(value)


def regime_text(summary) -> str:
    """', regime chaotic (Lyapunov exponent +0.12 1/s)' for a result (a mapping of metrics)
    with the chaos indicator; '' without it."""
    if "regime" not in summary:
        return ""
    code = regime_code(float(summary["regime"]))
    return (f", regime {REGIME_TEXT.get(code, code)} (Lyapunov exponent "
            f"{float(summary['lyapunov']):+.3g} 1/s)")
