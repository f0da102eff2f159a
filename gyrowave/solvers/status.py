"""The status codes stored with every result, and their words (no JAX: summaries, cubes
and reports read them without loading the solvers)."""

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
