"""Figures: one function per figure, each returning a matplotlib Figure.

=================  ===========================================  ===========  ==========
function           what                                         input        paper
=================  ===========================================  ===========  ==========
hydro              A55, B55, excitation amplitude and phase     the table    Figs. 5-6
verification       no-gyroscope pitch vs the exact solution     computed     Fig. 7
convergence        power vs step, solver, tolerance; divergence computed     Fig. 8
precession         phase plots, spectra over spin rates         computed     Fig. 9
response           precession and power, time and frequency     run files    Fig. 10
power_map          mean/rms power over two axes of a cube       a cube       Fig. 11
low_frequency      the low-frequency cases in each reading      computed     Fig. 12
coupling           the coupling readings side by side           cubes        (new)
tune               a tune record's path on the power map        tune record  (new)
schedule           optimal keys and power against --per axis    tune record  (new)
power_matrix       a power matrix and its site's scatter        PM.h5        (new)
ceiling            share of the limit against wave amplitude   CEILING.h5   (new)
=================  ===========================================  ===========  ==========

``gyrowave plot NAME [INPUT ...] [--set KEY=VALUE ...] --out FIG.png`` draws the same
(:data:`FIGURES`), and :func:`gyrowave.plots.style.save` writes a Figure as PNG, SVG or
PDF. Computed figures accept ``config`` and ``overrides`` like :func:`gyrowave.simulate`
(``simulation.duration`` etc. make them cheaper).
"""

from __future__ import annotations

from .ceiling import ceiling
from .convergence import convergence
from .dynamics import low_frequency, precession, response
from .hydro import hydro
from .maps import coupling, coupling_cubes, power_map
from .power_matrix import power_matrix
from .style import save
from .tuning import schedule, tune
from .verification import verification

# CLI name -> (function, inputs): "none" computed, "cube" exactly one cube, "runs" one or
# more run files or none (computed), "cubes" two or more cubes or none (computed), "tune"
# one tune record and optionally a cube (the background), "schedule" one schedule record,
# "matrix" one power matrix (PM.h5 of gyrowave power-matrix), "ceiling" one ceiling record
# (CEILING.h5 of gyrowave ceiling)
FIGURES = {
    "hydro": (hydro, "none"),
    "verification": (verification, "none"),
    "convergence": (convergence, "none"),
    "precession": (precession, "none"),
    "response": (response, "runs"),
    "power-map": (power_map, "cube"),
    "low-frequency": (low_frequency, "none"),
    "coupling": (coupling, "cubes"),
    "tune": (tune, "tune"),
    "schedule": (schedule, "schedule"),
    "power-matrix": (power_matrix, "matrix"),
    "ceiling": (ceiling, "ceiling"),
}

__all__ = ["FIGURES", "ceiling", "convergence", "coupling", "coupling_cubes", "hydro",
           "low_frequency", "power_map", "power_maps", "power_matrix", "precession", "response",
           "save", "schedule", "time_series", "tune", "verification"]


def power_maps(cube_path, out, metric: str = "mean_power", **axes):
    """:func:`power_map` of ``cube_path`` written to ``out``; returns the path."""
    return save(power_map(cube_path, metric, **axes), out)


def time_series(results, out, periods: float = 4.0):
    """:func:`response` of labelled runs (label -> RunResult or run file) written to
    ``out``; returns the path."""
    return save(response(results, periods=periods), out)
