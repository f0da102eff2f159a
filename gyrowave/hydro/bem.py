"""Pitch hydrodynamics of the AUV hull with the Capytaine BEM solver.

This module computes the frequency-dependent pitch added mass ``A55(omega)``,
pitch radiation damping ``B55(omega)`` and the pitch wave-excitation moment
of a fully submerged capsule-shaped AUV hull (a circular cylinder closed by two
hemispheres) in regular head waves, in infinitely deep water.

The hull, its mesh and body are in :mod:`gyrowave.hydro.hull`; the datasets' NetCDF
files and their reduction to the pitch table in :mod:`gyrowave.hydro.dataset`; this
module solves, and its public names include theirs.

Capytaine is an optional dependency: it is imported lazily, inside the
functions, so that ``import gyrowave.hydro.bem`` works without it. A function
that needs it raises :class:`ImportError` asking to ``pip install capytaine``.

Geometry and conventions
------------------------
* Axes: Capytaine's, ``z`` up, free surface at ``z = 0``. The hull axis is
  horizontal along ``x``, bow at ``+x``; the hull is centred at
  ``(0, 0, -submergence)``.
* Centre of gravity (rotation centre of the pitch dof):
  ``x_G = length/2 - lcg_from_bow`` and
  ``z_G = -submergence + diameter/2 - vcg_from_top``. For the default hull
  (Table I: L = 2 m, D = 0.243 m, LCG = 1 m from the bow, VCG = 0.133 m below
  the top of the hull) this is ``(0, 0, -0.3115)`` at 0.3 m axis depth, i.e.
  0.0115 m below the axis.
* Pitch dof: rigid rotation about the ``+y`` axis through the centre of
  gravity (Capytaine dof name ``"Pitch"``). With ``z`` up and bow at ``+x``,
  a positive pitch angle moves the bow *down*.
* Head waves: waves coming from ahead (from ``+x``) and propagating toward
  ``-x``, i.e. Capytaine ``wave_direction = pi`` (Capytaine's incident
  potential is ``-i g/omega exp(kz) exp(ik(x cos(beta) + y sin(beta)))``
  with the time factor ``exp(-i omega t)``, so ``beta`` is the propagation
  direction).
* Time convention: Capytaine defines complex amplitudes by
  ``x(t) = Re(X exp(-i omega t))`` (Capytaine docs, "Conventions": eq.
  ``time_convention_in_capytaine``). Its excitation force is given per metre
  of incident wave amplitude, with the incident wave elevation at the origin
  equal to ``Re(exp(-i omega t)) = cos(omega t)`` (crest at ``x = 0`` at
  ``t = 0``). Hence, for a regular wave of amplitude ``a``::

      M(t) = a Re(F exp(-i omega t)) = a |F| cos(omega t - arg F)

  and :func:`table_from_dataset` returns ``excitation_amplitude = |F|`` and
  ``excitation_phase = -arg F`` so that
  ``M(t) = a * excitation_amplitude * cos(omega t + excitation_phase)``, the
  phase being relative to the wave crest passing ``x = 0`` (which is the
  centre of gravity's ``x`` for the default hull).

Units: omega [rad/s], added mass A55 [kg m^2], radiation damping B55
[N m s] (= kg m^2/s), excitation amplitude [N m per m of wave amplitude],
excitation phase [rad].

Mesh and measured convergence
-----------------------------
The mesh is a structured surface of revolution (rings along the meridian
times sectors around the axis) built from one quarter (``x >= 0``,
``y >= 0``) and declared reflection-symmetric about the ``y = 0`` (xOz) and
``x = 0`` (yOz) planes, so Capytaine solves four problems of a quarter size
(the geometry is symmetric although the pitch/head-wave problem is not; the
hull-only symmetry is all Capytaine requires). Fully submerged bodies have no
irregular frequencies, so no lid is used.

The default ``panel_size`` = 0.04 m (largest panel edge, see
:func:`capsule_mesh`) gives 1080 panels for the default hull.

Formulation and measured convergence (Capytaine 3.0.0, Delhommeau Green
function). Capytaine's default ``"indirect"`` (source) formulation converges
slowly on this hull: A55 at 4.75 rad/s is 27.640, 27.309, 27.007, 26.780
kg m^2 on 1080, 2184, 4320, 8624 panels (observed order about 0.6, still
pre-asymptotic; the same without a free surface), and a 4:1 prolate spheroid's
pitch added mass is +4.8 % (1440 panels) and +2.5 % (5760) off Lamb's exact
value. The ``"direct"`` (source and dipole) formulation, :data:`DEFAULT_METHOD`,
gives +0.11 % and +0.08 % on the spheroid, and 26.027, 26.136, 26.157 kg m^2
for the hull (1080, 4320, 8624 panels; order about 1.7). So the direct
method is used, and the shipped table is its Richardson extrapolation over
three meshes (0.04, 0.028, 0.02 m: 1080, 2184, 4320 panels) with the order
measured, checked on a fourth (0.014 m, 8624 panels) at a few frequencies:
``tools/make_hydro_table.py``, :mod:`gyrowave.hydro.convergence`; the orders
and the estimated remaining errors are in the table's provenance
(``gyrowave/data/hydro_default.json``, key ``convergence``). The former
shipped table (indirect, 1080 panels) was high by 5.1-5.7 % in A55, 5.2-7.3 %
in B55 and 0.6-4.0 % in |F5| (1.8 % at 4.74 rad/s).

A single run of ``gyrowave hydro compute`` (one mesh, direct method, the
configuration's ``hydro.panel_size``) at the default 0.04 m is low by about
0.7 % (A55), 2.7 % (B55) and 1.6 % (|F5|; 4 % in its notch near 7 rad/s).

Roll (dof ``"Roll"``, ``roll=True``): rotation about ``+x`` through the CoG.
The hull is axisymmetric about its axis, so only the CoG's 0.0115 m offset
below the axis moves fluid: A44 is 0.009-0.013 kg m^2 (about the sway added
mass times 0.0115^2). In head waves the roll excitation
is zero by symmetry (hull and incident wave symmetric about xOz): measured
|F4| / max|F5| = 1.3e-17 (round-off); B44 is at most 3.5e-4 of max B55.

The tests (``tests/test_hydro_bem.py``) check the mesh, exact sphere and
spheroid added masses, the Haskind relation, the phase convention and the
shipped table's convergence.

Times (2-core machine, Capytaine 3.0.0, one frequency, Pitch and Roll): 1.2 s
(1080 panels), 3.2 s (2184), 6.6 s (4320), 26 s (8624), unloaded.
"""


from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

# the hull (hull.py) and the datasets (dataset.py) live beside this module; their public
# names stay importable from here
from .dataset import TABLE_KEYS, read_netcdf, roll_excitation, table_from_dataset, write_netcdf
from .hull import (
    DEFAULT_PANEL_SIZE,
    PITCH,
    ROLL,
    capsule_mesh,
    centre_of_gravity,
    import_capytaine,
    pitch_body,
)

__all__ = [
    "DEFAULT_OMEGAS",
    "LOW_OMEGAS",
    "HIGH_OMEGAS",
    "DEFAULT_PANEL_SIZE",
    "capsule_mesh",
    "pitch_body",
    "compute_dataset",
    "compute_infinite_frequency",
    "write_netcdf",
    "read_netcdf",
    "table_from_dataset",
    "TABLE_KEYS",
    "centre_of_gravity",
    "roll_excitation",
]

#: The shipped table's first band [rad/s]: 80 nodes 0.0987 rad/s apart (computed first).
LOW_OMEGAS = np.linspace(0.2, 8.0, 80)
#: Its extension [rad/s]: 42 nodes, 8.25 to 13.5 rad/s 0.25 apart and 13.625 to 16 rad/s
#: 0.125 apart, where B55 has fallen to 1.5e-4 of its peak (it decays like exp(-2 k d),
#: k = omega^2 / g), so that the radiation kernel's fit (:mod:`gyrowave.hydro.radiation`)
#: sees its whole support. 0.25 rad/s keeps about 10 nodes per period of the excitation's
#: phase oscillation (the wave number changes by 2 pi over the hull's length every
#: 30.8 / omega rad/s); above 13.5 rad/s, where B55 is below 1e-2 of its peak and undulates
#: (its second differences in log change sign node to node), 0.25 rad/s left the spline 3.5 %
#: off at the midpoints (measured on the 1080-panel mesh), hence the halved spacing.
HIGH_OMEGAS = np.concatenate([np.linspace(8.25, 13.5, 22), np.linspace(13.625, 16.0, 20)])
#: Default angular frequencies of the shipped table [rad/s] (both bands, 122 nodes), and of
#: ``gyrowave hydro compute``.
DEFAULT_OMEGAS = np.concatenate([LOW_OMEGAS, HIGH_OMEGAS])

#: Head waves: propagating toward -x (coming from the bow at +x) [rad].
HEAD_WAVE_DIRECTION = np.pi

#: Capytaine's boundary-integral formulation used by default. ``"direct"`` (source and
#: dipole distribution, potential solved on the hull) converges much faster on this hull
#: than Capytaine's own default ``"indirect"`` (source distribution): measured on a 4:1
#: prolate spheroid against Lamb's exact pitch added mass, +0.11 % (direct) against +4.8 %
#: (indirect) at 1440 panels; see the module docstring.
DEFAULT_METHOD = "direct"
METHODS = ("direct", "indirect")


def compute_dataset(
    omegas,
    *,
    length=2.0,
    diameter=0.243,
    submergence=0.3,
    vcg_from_top=0.133,
    lcg_from_bow=1.0,
    panel_size=DEFAULT_PANEL_SIZE,
    rho=1025.0,
    g=9.81,
    progress=False,
    wave_direction=HEAD_WAVE_DIRECTION,
    free_surface=0.0,
    method=DEFAULT_METHOD,
    roll=False,
    allow_sphere=False,
):
    """Solve the pitch radiation and head-wave diffraction problems with Capytaine.

    Parameters
    ----------
    omegas : array_like
        Angular frequencies [rad/s], > 0.
    length, diameter, submergence : float, optional
        Hull length [m] (default 2.0), diameter [m] (0.243) and depth of the
        axis below the free surface [m] (0.3, must be > diameter/2).
    vcg_from_top, lcg_from_bow : float, optional
        CoG position: below the top of the hull [m] (0.133) and aft of the bow
        tip [m] (1.0).
    panel_size : float, optional
        Largest panel edge [m] (default :data:`DEFAULT_PANEL_SIZE`).
    rho : float, optional
        Water density [kg/m^3] (1025).
    g : float, optional
        Gravity [m/s^2] (9.81).
    progress : bool, optional
        Show Capytaine's progress bar.
    wave_direction : float, optional
        Propagation direction of the incident waves [rad], Capytaine's
        convention. Default ``pi``: head waves coming from the bow (``+x``)
        and travelling toward ``-x``.
    free_surface : float, optional
        ``0.0`` (default) for the free surface at ``z = 0`` in infinite depth;
        ``numpy.inf`` for an unbounded fluid without free surface (then the
        diffraction problem is meaningless and only radiation is solved: the
        dataset has ``added_mass`` and ``radiation_damping`` only, the latter
        zero). Any other value is a :class:`ValueError`.
    method : str, optional
        Capytaine's boundary-integral formulation, ``"direct"`` (default,
        :data:`DEFAULT_METHOD`) or ``"indirect"``.
    roll : bool, optional
        Also solve the ``"Roll"`` radiation problem (rotation about ``+x`` through the
        CoG); the dataset then has the 2x2 (Pitch, Roll) coefficient matrices and the
        roll excitation.
    allow_sphere : bool, optional
        Accept ``length == diameter`` (see :func:`pitch_body`).

    Returns
    -------
    xarray.Dataset
        The dataset of :func:`capytaine.BEMSolver.fill_dataset` /
        :func:`capytaine.assemble_dataset` (``added_mass``,
        ``radiation_damping`` and, with a free surface, ``excitation_force``,
        ``Froude_Krylov_force``, ``diffraction_force``; complex amplitudes in
        Capytaine's ``exp(-i omega t)`` convention, per metre of wave
        amplitude), with provenance attributes ``gyrowave_*`` (all the
        inputs, panel count, Capytaine version, date).
    """
    cpt = import_capytaine()
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    free_surface = _check_inputs(omegas, method, free_surface)
    body = pitch_body(
        length, diameter, submergence, vcg_from_top, lcg_from_bow, panel_size=panel_size,
        roll=roll, allow_sphere=allow_sphere,
    )
    solver = cpt.BEMSolver(method=method)
    if free_surface == 0.0:
        ds = _solve_free_surface(solver, body, omegas, rho, g, wave_direction, roll, progress)
    else:
        ds = _solve_unbounded(cpt, solver, body, omegas, rho, g, roll, progress)
    ds.attrs.update(_provenance(cpt, body, length, diameter, submergence, vcg_from_top,
                                lcg_from_bow, panel_size, method, rho, g, wave_direction,
                                free_surface))
    return ds


def compute_infinite_frequency(
    *,
    length=2.0,
    diameter=0.243,
    submergence=0.3,
    vcg_from_top=0.133,
    lcg_from_bow=1.0,
    panel_size=DEFAULT_PANEL_SIZE,
    rho=1025.0,
    g=9.81,
    method=DEFAULT_METHOD,
    roll=False,
):
    """The infinite-frequency added masses: Capytaine's radiation problem at
    ``omega = inf`` (free surface at ``z = 0`` where the potential vanishes, infinite
    depth), the ``A_inf`` of the Cummins equation (:mod:`gyrowave.hydro.radiation`).

    Parameters are those of :func:`compute_dataset` (the same hull, mesh and formulation).

    Returns
    -------
    dict
        ``A55_inf`` [kg m^2] (pitch about the CoG), with ``roll``: ``A44_inf`` [kg m^2];
        ``nb_panels``, ``area_m2`` (the mesh) and ``method``. The damping at infinite
        frequency is zero (no waves radiate), which Capytaine returns.
    """
    cpt = import_capytaine()
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    body = pitch_body(length, diameter, submergence, vcg_from_top, lcg_from_bow,
                      panel_size=panel_size, roll=roll)
    dofs = [PITCH, ROLL] if roll else [PITCH]
    problems = [cpt.RadiationProblem(body=body, omega=np.inf, water_depth=np.inf,
                                     radiating_dof=d, rho=float(rho), g=float(g))
                for d in dofs]
    results = cpt.BEMSolver(method=method).solve_all(problems, progress_bar=False)
    by_dof = {r.radiating_dof: r for r in results}
    out = {"A55_inf": float(by_dof[PITCH].added_mass[PITCH])}
    if roll:
        out["A44_inf"] = float(by_dof[ROLL].added_mass[ROLL])
    out.update(nb_panels=int(body.mesh.nb_faces),
               area_m2=float(body.mesh.merged().faces_areas.sum()), method=str(method))
    return out


def _check_inputs(omegas, method, free_surface):
    """Refuse bad frequencies, formulation or free surface; the free surface as a float."""
    if omegas.ndim != 1 or omegas.size == 0 or not np.all(omegas > 0):
        raise ValueError("omegas must be a non-empty 1-D array of positive frequencies [rad/s]")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    free_surface = float(free_surface)
    if not (free_surface == 0.0 or free_surface == np.inf):
        raise ValueError(
            f"free_surface must be 0.0 (free surface at z = 0) or numpy.inf (unbounded "
            f"fluid), got {free_surface}"
        )
    return free_surface


def _solve_free_surface(solver, body, omegas, rho, g, wave_direction, roll, progress):
    """Radiation and diffraction with the free surface at ``z = 0``, infinite depth."""
    import xarray as xr

    coords = {
        "omega": omegas,
        "radiating_dof": [PITCH, ROLL] if roll else [PITCH],
        "water_depth": [np.inf],
        "rho": [float(rho)],
        "g": [float(g)],
        "wave_direction": [float(wave_direction)],
    }
    test_matrix = xr.Dataset(coords=coords)
    return solver.fill_dataset(test_matrix, body, progress_bar=bool(progress))


def _solve_unbounded(cpt, solver, body, omegas, rho, g, roll, progress):
    """Pitch radiation in an unbounded fluid (no free surface), assembled here.

    Capytaine's test matrices have no ``free_surface`` key (fill_dataset only warns
    "Unrecognized key" and solves *with* a free surface) and assemble_dataset drops
    free_surface=inf results, so the unbounded-fluid problems are built and assembled here.
    """
    import xarray as xr

    if roll:
        raise ValueError("roll=True needs the free surface (free_surface=0.0)")
    problems = [
        cpt.RadiationProblem(body=body, free_surface=np.inf, water_depth=np.inf,
                             omega=float(w), radiating_dof=PITCH, rho=float(rho),
                             g=float(g))
        for w in omegas
    ]
    results = solver.solve_all(problems, progress_bar=bool(progress))
    results = sorted(results, key=lambda r: r.omega)  # solve_all may regroup them
    dims = ("omega", "radiating_dof", "influenced_dof")
    a = np.array([[[r.added_mass[PITCH]]] for r in results], dtype=float)
    b = np.array([[[r.radiation_damping[PITCH]]] for r in results], dtype=float)
    return xr.Dataset(
        {"added_mass": (dims, a), "radiation_damping": (dims, b)},
        coords={
            "omega": np.array([float(r.omega) for r in results]),
            "radiating_dof": [PITCH],
            "influenced_dof": [PITCH],
            "rho": float(rho),
            "g": float(g),
            "water_depth": np.inf,
            "free_surface": np.inf,
        },
    )


def _provenance(cpt, body, length, diameter, submergence, vcg_from_top, lcg_from_bow,
                panel_size, method, rho, g, wave_direction, free_surface):
    """The ``gyrowave_*`` attributes of a computed dataset: every input, the mesh, the
    Capytaine version and the date."""
    cog = centre_of_gravity(length, diameter, submergence, vcg_from_top, lcg_from_bow)
    return {
        "gyrowave_module": __name__,
        "gyrowave_length_m": float(length),
        "gyrowave_diameter_m": float(diameter),
        "gyrowave_submergence_m": float(submergence),
        "gyrowave_vcg_from_top_m": float(vcg_from_top),
        "gyrowave_lcg_from_bow_m": float(lcg_from_bow),
        "gyrowave_rotation_centre_m": [float(c) for c in cog],
        "gyrowave_panel_size_m": float(panel_size),
        "gyrowave_nb_panels": int(body.mesh.nb_faces),
        "gyrowave_mesh_area_m2": float(body.mesh.merged().faces_areas.sum()),
        "gyrowave_method": str(method),
        "gyrowave_rho_kg_m3": float(rho),
        "gyrowave_g_m_s2": float(g),
        "gyrowave_wave_direction_rad": float(wave_direction),
        "gyrowave_free_surface": float(free_surface),
        "gyrowave_water_depth": "infinite",
        "gyrowave_capytaine_version": str(cpt.__version__),
        "gyrowave_date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def parse_omegas(text: str | None) -> np.ndarray:
    """``gyrowave hydro compute --omegas``: 'LO:HI:N' (N evenly spaced) or a comma list
    [rad/s]; None: :data:`DEFAULT_OMEGAS` (the shipped table's). A ConfigError otherwise."""
    from ..config import ConfigError

    if text is None:
        return DEFAULT_OMEGAS
    try:
        if ":" in text:
            lo, hi, n = text.split(":")
            w = np.linspace(float(lo), float(hi), int(n))
        else:
            w = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise ConfigError(f"--omegas {text!r}: accepted: LO:HI:N or a comma-separated list "
                          "of frequencies [rad/s]") from None
    if w.size < 2 or not np.all(np.isfinite(w)) or w[0] <= 0 or np.any(np.diff(w) <= 0):
        raise ConfigError(f"--omegas {text!r}: need >= 2 positive, strictly increasing "
                          "frequencies [rad/s]")
    return w
