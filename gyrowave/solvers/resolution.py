"""The step policy of the fixed-step exprk4 solver, in one place.

Every limit at which :mod:`gyrowave.solvers.expint` is validated, the default and the
automatic choice of substeps per output step, and the three step checks: the wave and the
coupled oscillation (:func:`check_resolution`, with the published coupling's step cap), the
literal first-order form's rate (:func:`check_first_order`) and the free-roll model
(:func:`check_roll`). The frequencies come from :mod:`gyrowave.physics.derived`; the
configuration edge (:mod:`gyrowave.edge`) computes them for its cells and calls the checks
here. A refusal is a :class:`~gyrowave.config.ConfigError` naming ``simulation.substeps``
and what to set.

Numpy only: nothing here compiles.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..config import ConfigError

# Largest omega h [rad] of the fastest non-stiff oscillation at which the method is
# validated. On the paper grid the coupled precession-pitch oscillation reaches 42.8 rad/s
# (omega h = 0.71 at h = 1/60 s) and every one of the 8 000 cells is within 4.3e-4 of the
# adaptive reference in mean power; with the spin raised to 71 000 rpm (omega h = 1.09) the
# worst of 15 cells is 6.5e-4 (tests/test_expint.py, slow).
MAX_PHASE_PER_STEP = 1.1


# The published coupling creates energy and drives the gimbal into large, fast excursions
# that the linear frequencies above do not see: on the paper grid at h = 1/60 s its worst
# cell is 5 % off (181 cells beyond 1e-3); at h = 1/240 s all 8 000 are within 4.6e-4.
MAX_STEP_PUBLISHED = 0.05 / 12
DEFAULT_STEP = {"conservative": 0.05 / 3, "published": MAX_STEP_PUBLISHED,  # [s]
                "literal": 0.05 / 3}


# The literal reading's first-order form is integrated explicitly (no stiff linear term):
# its rate lambda = (c + h^2/M)/B_g (gyrowave.physics.derived.first_order_rate) must keep h lambda
# inside the validated range. RK4's real stability limit is 2.79; on the paper grid the rate
# peaks at 126.7 1/s (5.7 rad/s, B_g 0.1 N m s, 40 000 rpm: h lambda = 2.11 at h = 1/60 s),
# where the mean power is within 4e-5 of the reference (6.8e-5 at 4.72 rad/s, h lambda
# 1.96; tests/test_readings.py).
MAX_FIRST_ORDER_RATE_STEP = 2.2


def default_substeps(dt: float, coupling: str) -> int:
    """The default number of steps per output step ``dt`` [s] for a coupling: the fewest
    with h <= DEFAULT_STEP (3 and 12 at dt = 0.05 s)."""
    return max(1, math.ceil(dt / DEFAULT_STEP[coupling] - 1e-9))


# Largest omega h [rad] of the free-roll model's fastest oscillation at which exprk4 is
# validated. On the paper grid at omega h = 1.1 (13 substeps at 40 000 rpm) 3 of 8 000 cells
# failed the energy audit (B_g 0.1 N m s, 40 000 rpm; worst |integration_error| 1e-3); at
# 0.55 (26 substeps) none did, the worst being 3.7e-5.
MAX_PHASE_PER_STEP_ROLL = 0.55

# The most exprk4 substeps per output step that simulation.substeps = 0 (automatic) picks:
# h = dt / 64 (0.78 ms at dt = 0.05 s) resolves the coupled oscillation to 1 400 rad/s and
# the free-roll model's to 700 rad/s (the roll model at 100 000 rpm needs 62). The cost of
# a cell grows with the substeps (64 is 21 times the default 3); beyond it give
# simulation.substeps explicitly, or an adaptive simulation.solver.
MAX_AUTO_SUBSTEPS = 64

COUPLINGS = tuple(DEFAULT_STEP)


def _fastest(frequencies: dict) -> float:
    # the largest of the arrays of a dict of frequencies [rad/s]
    return float(max(np.max(v) for v in frequencies.values()))


def roll_substeps(frequencies: dict, dt: float) -> int:
    """The fewest substeps per output step ``dt`` [s] that resolve the free-roll model's
    ``frequencies`` (:func:`gyrowave.physics.derived.roll_frequencies`) [rad/s] at omega h
    <= :data:`MAX_PHASE_PER_STEP_ROLL`: 25 at 40 000 rpm, dt 0.05 s, for the bound without
    added masses."""
    return max(1, math.ceil(_fastest(frequencies) * dt / MAX_PHASE_PER_STEP_ROLL - 1e-9))


def check_resolution(frequencies: dict, dt: float, substeps: int, coupling: str, *,
                     describe: Callable[[int], str] | None = None) -> None:
    """Refuse an exprk4 step outside the validated range (raises ConfigError).

    ``frequencies``: the ``wave`` and ``coupled`` arrays [rad/s] (the wave frequency and
    :func:`gyrowave.physics.derived.coupled_frequency`), and with radiation with memory
    ``radiation``, the largest pole modulus of the memory states (:func:`gyrowave.edge.
    memory_frequency`). The fixed step h = dt / substeps [s] must keep omega h <=
    MAX_PHASE_PER_STEP for each (for the memory's poles well inside RK4's stability
    region, |h p| <= 2.8), and for ``coupling =
    'published'`` h <= MAX_STEP_PUBLISHED. ``coupling`` has no default: a caller that
    forgot it would silently skip the published cap. ``describe``, when given, names the
    cell at a flat index (of the frequencies' shape) in the message: the worst one.
    """
    if coupling not in COUPLINGS:
        raise ConfigError(f"simulation.coupling = {coupling!r}: accepted: "
                          + ", ".join(repr(c) for c in COUPLINGS))
    h = dt / substeps
    if coupling == "published" and h > MAX_STEP_PUBLISHED * (1 + 1e-12):
        raise ConfigError(
            f"simulation.substeps = {substeps}: with simulation.coupling = 'published' the "
            f"exprk4 step dt / substeps = {h:.3g} s exceeds the validated "
            f"{MAX_STEP_PUBLISHED:.3g} s; set simulation.substeps >= "
            f"{math.ceil(dt / MAX_STEP_PUBLISHED - 1e-9)} (0 chooses it), or "
            f"simulation.solver = 'tsit5' (adaptive)")
    worst = {k: np.asarray(frequencies[k], dtype=float)
             for k in ("wave", "coupled", "radiation") if k in frequencies}
    name, freq = max(((k, float(np.max(v))) for k, v in worst.items()), key=lambda kv: kv[1])
    if freq * h > MAX_PHASE_PER_STEP:
        where = ""
        if describe is not None:
            shape = np.broadcast_shapes(*(v.shape for v in worst.values()))
            text = describe(int(np.argmax(np.broadcast_to(worst[name], shape))))
            where = f" at cell ({text})" if text else ""
        label = {"coupled": "coupled precession-pitch",
                 "radiation": "radiation memory's fastest pole"}.get(name, name)
        need = math.ceil(freq * dt / MAX_PHASE_PER_STEP)
        raise ConfigError(
            f"simulation.substeps = {substeps}: the {label} frequency reaches {freq:.3g} "
            f"rad/s{where}, and the exprk4 step dt / substeps = {h:.3g} s resolves up to "
            f"{MAX_PHASE_PER_STEP / h:.3g} rad/s (validated range); set simulation.substeps "
            f">= {need} (0 chooses it), or simulation.solver = 'tsit5' (adaptive)")


def check_first_order(rates, dt: float, substeps: int) -> None:
    """Refuse a step outside the validated range of the first-order literal form (raises
    ConfigError). ``rates``: :func:`gyrowave.physics.derived.first_order_rate` of the
    cells [1/s]."""
    h = dt / substeps
    rate = float(np.max(rates)) if np.size(rates) else 0.0
    if rate * h > MAX_FIRST_ORDER_RATE_STEP:
        need = math.ceil(rate * dt / MAX_FIRST_ORDER_RATE_STEP)
        raise ConfigError(
            f"simulation.substeps = {substeps}: with simulation.coupling = 'literal' the "
            f"first-order precession has the rate (c + h^2/M)/B_g = {rate:.3g} 1/s, and the "
            f"exprk4 step dt / substeps = {h:.3g} s is validated up to "
            f"{MAX_FIRST_ORDER_RATE_STEP / h:.3g} 1/s; set simulation.substeps >= {need}, "
            "raise pto.damping, or simulation.solver = 'tsit5' (adaptive)")


def check_roll(frequencies: dict, dt: float, substeps: int) -> None:
    """Refuse an exprk4 step that does not resolve the free-roll model (raises ConfigError):
    the faster of its ``roll`` and ``roll_coupled`` frequencies
    (:func:`gyrowave.physics.derived.roll_frequencies`) [rad/s] must keep omega h <=
    MAX_PHASE_PER_STEP_ROLL."""
    h = dt / substeps
    freq = _fastest(frequencies)
    if freq * h > MAX_PHASE_PER_STEP_ROLL:
        need = math.ceil(freq * dt / MAX_PHASE_PER_STEP_ROLL - 1e-9)
        raise ConfigError(
            f"simulation.substeps = {substeps}: with auv.roll = true the roll-precession "
            f"oscillation reaches {freq:.3g} rad/s, and the exprk4 step dt / substeps = "
            f"{h:.3g} s resolves up to {MAX_PHASE_PER_STEP_ROLL / h:.3g} rad/s (validated "
            f"range); set simulation.substeps >= {need} (0 chooses it), "
            "or simulation.solver = 'tsit5' (adaptive)")


def check_step(frequencies: dict, dt: float, substeps: int, coupling: str, *,
               describe: Callable[[int], str] | None = None) -> None:
    """All three step checks of one run or block of cells (raises ConfigError).

    ``frequencies``: ``wave`` and ``coupled`` [rad/s], ``first_order_rate`` [1/s] where the
    structure is first order (its ``coupled`` then does not apply: no precession
    oscillation), and ``roll`` and ``roll_coupled`` [rad/s] with free roll."""
    if "first_order_rate" in frequencies:
        check_first_order(frequencies["first_order_rate"], dt, substeps)
        frequencies = dict(frequencies, coupled=np.zeros_like(frequencies["coupled"]))
    check_resolution(frequencies, dt, substeps, coupling, describe=describe)
    if "roll" in frequencies:
        check_roll({k: frequencies[k] for k in ("roll", "roll_coupled")}, dt, substeps)


def needed_substeps(frequencies: dict, dt: float, coupling: str) -> tuple[int, str, int]:
    """The fewest exprk4 substeps per output step ``dt`` [s] that pass every step check of
    :func:`check_step` for the ``frequencies`` (as there; arrays of one shape): (substeps,
    what sets them, the flat index of the cell that does). The checks: omega h <=
    MAX_PHASE_PER_STEP for the wave, the coupled oscillation and the radiation memory's
    fastest pole (the first-order literal form: its rate, h lambda <=
    MAX_FIRST_ORDER_RATE_STEP), omega h <= MAX_PHASE_PER_STEP_ROLL for the free-roll
    model, and h <= MAX_STEP_PUBLISHED for the published coupling."""
    shape = np.shape(frequencies["wave"])
    need = [(1, "", 0)]

    def add(values, limit: float, what: str) -> None:
        v = np.broadcast_to(np.asarray(values, dtype=float), shape)
        # a cell with no finite frequency (J = 0, omega outside the table) sets nothing:
        # the edge refuses it with its own message
        v = np.where(np.isfinite(v), v, 0.0)
        i = int(np.argmax(v)) if v.size else 0
        fastest = float(v.flat[i]) if v.size else 0.0
        need.append((max(1, math.ceil(fastest * dt / limit)),
                     f"{what} {fastest:.3g} {'1/s' if 'rate' in what else 'rad/s'}", i))

    if coupling == "published":
        need.append((math.ceil(dt / MAX_STEP_PUBLISHED - 1e-9),
                     f"the published coupling's step {MAX_STEP_PUBLISHED:.3g} s", 0))
    add(frequencies["wave"], MAX_PHASE_PER_STEP, "the wave")
    if "first_order_rate" in frequencies:
        add(frequencies["first_order_rate"], MAX_FIRST_ORDER_RATE_STEP,
            "the first-order precession rate")
    else:
        add(frequencies["coupled"], MAX_PHASE_PER_STEP,
            "the coupled precession-pitch oscillation")
    if "radiation" in frequencies:
        add(frequencies["radiation"], MAX_PHASE_PER_STEP, "the radiation memory's fastest pole")
    if "roll" in frequencies:
        add(np.maximum(*np.broadcast_arrays(*(np.asarray(frequencies[k], dtype=float)
                                             for k in ("roll", "roll_coupled")))),
            MAX_PHASE_PER_STEP_ROLL, "the roll-precession oscillation")
    return max(need, key=lambda n: n[0])


def choose_substeps(frequencies: dict, dt: float, coupling: str, default: int,
                    at_least: int = 0, *, describe: Callable[[int], str] | None = None
                    ) -> tuple[int, str]:
    """The automatic choice (``simulation.substeps = 0``): the substeps the fastest cell
    needs (:func:`needed_substeps`), never fewer than ``default`` (the config's default)
    nor ``at_least``, at most :data:`MAX_AUTO_SUBSTEPS` (beyond it a ConfigError says what
    to set); and a one-line note of what it picked ('' when ``default``). ``describe``
    names the cell at a flat index ('' for nothing to add)."""
    need, what, i = needed_substeps(frequencies, dt, coupling)
    where = describe(i) if describe is not None else ""
    where = f" at ({where})" if where else ""
    if need > MAX_AUTO_SUBSTEPS:
        raise ConfigError(
            f"simulation.substeps = 0 (automatic): {what}{where} needs {need} exprk4 "
            f"substeps per output step, more than the automatic cap {MAX_AUTO_SUBSTEPS}; "
            f"set simulation.substeps >= {need} explicitly, or simulation.solver = 'tsit5' "
            "(adaptive)")
    chosen = max(need, default, at_least)
    if chosen == default:
        return default, ""
    why = (f"for {what}{where}" if chosen == need else "as the cube it starts from was computed")
    note = (f"simulation.substeps = 0 (automatic): {chosen} exprk4 substeps per output step "
            f"(h = {dt / chosen * 1e3:.3g} ms) {why}; default "
            f"{default}, cap {MAX_AUTO_SUBSTEPS}")
    return chosen, note
