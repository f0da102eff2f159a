"""The words a tune run stops with (no JAX: the record and the summaries read them)."""

from __future__ import annotations

STOP_REASONS = ("converged", "iteration limit", "bound", "stalled", "untrustworthy gradient",
                "failed",
                # a lane whose start the chaos indicator marks chaotic takes no step
                # (simulation.lyapunov; gyrowave.tuning.chaos_check)
                "chaotic start")
# the stop reason of a result that is the best feasible point a lane evaluated (and of one
# that is the cube's best feasible cell), not its final iterate
BEST_SEEN = "best feasible point seen"
BEST_CELL = "the cube's best feasible cell"


def stop_kind(reason: str) -> str:
    """A stop reason without its details ('best feasible point seen, iteration 52 (final
    iterate: bound, infeasible)' -> 'best feasible point seen'), for counts."""
    return reason.split(" (")[0].split(", iteration")[0]
