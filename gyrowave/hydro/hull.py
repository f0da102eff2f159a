"""The capsule hull for Capytaine: its geometry rule, mesh, centre of gravity and body.

A fully submerged capsule (a circular cylinder closed by two hemispheres), axis along ``x``,
bow at ``+x``, centred at ``(0, 0, -submergence)`` in Capytaine's axes (``z`` up, free
surface at ``z = 0``). The mesh is a structured surface of revolution built from one
quarter (``x >= 0``, ``y >= 0``) and declared reflection-symmetric about the ``xOz`` and
``yOz`` planes. The conventions (dofs, CoG, waves) and the measured convergence are in
:mod:`gyrowave.hydro.bem`, which solves on these bodies and re-exports these names.

Capytaine is imported lazily, inside the functions that need it.
"""

from __future__ import annotations

import math

import numpy as np

#: Default largest panel edge length [m] (see :mod:`gyrowave.hydro.bem` for the
#: measured convergence).
DEFAULT_PANEL_SIZE = 0.04

#: Capytaine's dof names of the pitch and roll rotations about the centre of gravity.
PITCH = "Pitch"
ROLL = "Roll"


def import_capytaine():
    """Capytaine, or an :class:`ImportError` saying how to install it."""
    try:
        import capytaine as cpt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "gyrowave.hydro.bem needs Capytaine to compute hydrodynamic coefficients: "
            "pip install capytaine   (or: pip install 'gyrowave[hydro]')"
        ) from exc
    return cpt


def check_geometry(length, diameter, submergence=None, *, allow_sphere=False):
    """Refuse a hull outside the rule (a :class:`ValueError` naming the values [m]).

    The rule is the configuration's (``auv.diameter < auv.length``): positive
    ``diameter < length``; ``allow_sphere`` also accepts ``length == diameter`` (a sphere,
    the degenerate capsule: validation runs against exact sphere results only). With
    ``submergence`` [m] (the axis depth), the hull must be fully submerged
    (``submergence > diameter / 2``).
    """
    length = float(length)
    diameter = float(diameter)
    if not (diameter > 0 and length > 0):
        raise ValueError(f"length and diameter must be positive, got {length}, {diameter}")
    if length < diameter or (length == diameter and not allow_sphere):
        raise ValueError(
            f"a capsule hull needs diameter < length, got diameter={diameter} m, "
            f"length={length} m"
        )
    if submergence is not None and not float(submergence) > diameter / 2:
        raise ValueError(
            f"the hull must be fully submerged: submergence={submergence} m must be > "
            f"diameter/2 = {diameter / 2} m"
        )


def capsule_quarter(length, diameter, panel_size):
    """Vertices and faces of the x >= 0, y >= 0 quarter of a capsule centred at 0.

    Parameters
    ----------
    length, diameter : float
        Hull length, caps included, and diameter [m].
    panel_size : float
        Largest panel edge [m].

    Returns
    -------
    vertices : numpy.ndarray, shape (n, 3)
        Vertex positions [m].
    faces : list of list of int
        Vertex indices of each panel (quadrangles, triangles at the tip), outward normals.
    counts : tuple of int
        (segments of the half cylinder's meridian, of a cap's meridian, sectors over the
        half turn).
    """
    r = diameter / 2.0
    half_cyl = length / 2.0 - r
    # Meridian (profile) of the x >= 0 half, from the mid-section (x=0) to the nose tip.
    n_cyl = max(1, math.ceil(half_cyl / panel_size)) if half_cyl > 0 else 0
    n_cap = max(2, math.ceil((0.5 * math.pi * r) / panel_size))
    # Sectors around the axis over the half turn y >= 0 (theta in [0, pi]).
    n_th = max(2, math.ceil(math.pi * r / panel_size))

    xs = list(np.linspace(0.0, half_cyl, n_cyl + 1)) if n_cyl > 0 else [0.0]
    rhos = [r] * len(xs)
    phis = np.linspace(0.0, 0.5 * math.pi, n_cap + 1)[1:]  # angle from the mid-plane of the cap
    xs += list(half_cyl + r * np.sin(phis))
    rhos += list(r * np.cos(phis))
    rhos[-1] = 0.0  # exact tip
    xs = np.asarray(xs)
    rhos = np.asarray(rhos)

    theta = np.linspace(0.0, math.pi, n_th + 1)  # y = rho sin(theta) >= 0, z = rho cos(theta)
    n_ring = len(xs) - 1  # rings 0..n_ring-1 have rho > 0, the last point is the tip
    vertices = []
    for i in range(n_ring):
        for t in theta:
            vertices.append((xs[i], rhos[i] * math.sin(t), rhos[i] * math.cos(t)))
    tip = len(vertices)
    vertices.append((xs[-1], 0.0, 0.0))

    def vid(i, j):
        return i * (n_th + 1) + j

    faces = []
    # Orientation: with P(x, theta) = (x, rho sin(theta), rho cos(theta)),
    # dP/dx x dP/dtheta is along +e_rho (outward) on the cylinder, so faces are
    # listed (i, j) -> (i+1, j) -> (i+1, j+1) -> (i, j+1) (right-hand rule gives
    # the outward normal; checked for every face in the tests).
    for i in range(n_ring - 1):
        for j in range(n_th):
            faces.append([vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)])
    i = n_ring - 1
    for j in range(n_th):
        faces.append([vid(i, j), tip, vid(i, j + 1)])
    return np.asarray(vertices, dtype=float), faces, (n_cyl, n_cap, n_th)


def capsule_mesh(length, diameter, submergence, *, panel_size=DEFAULT_PANEL_SIZE, name=None):
    """Capytaine mesh of a capsule (cylinder with hemispherical ends).

    The hull axis is along ``x`` (bow at ``+x``), the centre of the hull is at
    ``(0, 0, -submergence)`` and the normals point outward (into the fluid).

    The surface is a structured surface of revolution: the meridian is cut
    into segments of length at most ``panel_size`` (straight part and quarter
    circles of the caps), the circumference into ``2 * ceil(pi r / panel_size)``
    sectors, so no panel edge is longer than ``panel_size``. The last ring of
    each cap is made of triangles meeting at the tip. The mesh is returned as
    a :class:`capytaine.ReflectionSymmetricMesh` (planes ``xOz`` and ``yOz``)
    for a 4x faster resolution; call ``.merged()`` for a plain mesh.

    Parameters
    ----------
    length : float
        Overall length of the hull, caps included [m].
    diameter : float
        Hull diameter [m]; must be <= length.
    submergence : float
        Depth of the hull axis below the free surface [m]; must be
        > diameter/2 (fully submerged). Use ``numpy.inf``-free values; for an
        infinite fluid, see ``free_surface=np.inf`` in
        :func:`gyrowave.hydro.bem.compute_dataset`.
    panel_size : float, optional
        Largest panel edge length [m] (default :data:`DEFAULT_PANEL_SIZE`).
    name : str, optional
        Mesh name.

    Returns
    -------
    capytaine.ReflectionSymmetricMesh
        The closed hull surface.
    """
    cpt = import_capytaine()
    check_geometry(length, diameter, allow_sphere=True)  # the mesher itself handles a sphere
    panel_size = float(panel_size)
    if not panel_size > 0:
        raise ValueError(f"panel_size must be positive, got {panel_size}")
    vertices, faces, _ = capsule_quarter(float(length), float(diameter), panel_size)
    vertices[:, 2] -= float(submergence)
    name = name or f"capsule_L{length:g}_D{diameter:g}_z{-float(submergence):g}"
    quarter = cpt.Mesh(vertices=vertices, faces=faces, name=f"quarter_of_{name}")
    half = cpt.ReflectionSymmetricMesh(quarter, plane="xOz", name=f"half_of_{name}")
    return cpt.ReflectionSymmetricMesh(half, plane="yOz", name=name)


def centre_of_gravity(length, diameter, submergence, vcg_from_top, lcg_from_bow):
    """Position of the centre of gravity in Capytaine's axes [m].

    Parameters
    ----------
    length, diameter, submergence : float
        Hull length, diameter and axis depth [m] (see :func:`capsule_mesh`).
    vcg_from_top : float
        Vertical distance of the CoG below the top of the hull [m].
    lcg_from_bow : float
        Longitudinal distance of the CoG aft of the bow tip [m].

    Returns
    -------
    numpy.ndarray, shape (3,)
        ``(length/2 - lcg_from_bow, 0, -submergence + diameter/2 - vcg_from_top)``.
    """
    return np.array(
        [
            float(length) / 2.0 - float(lcg_from_bow),
            0.0,
            -float(submergence) + float(diameter) / 2.0 - float(vcg_from_top),
        ]
    )


def pitch_body(
    length,
    diameter,
    submergence,
    vcg_from_top,
    lcg_from_bow,
    *,
    panel_size=DEFAULT_PANEL_SIZE,
    name="auv",
    roll=False,
    allow_sphere=False,
):
    """Capytaine floating body with the dof ``"Pitch"`` (and optionally ``"Roll"``) about
    the CoG.

    Parameters
    ----------
    length : float
        Overall hull length [m].
    diameter : float
        Hull diameter [m].
    submergence : float
        Depth of the hull axis [m], > diameter/2.
    vcg_from_top : float
        CoG distance below the top of the hull [m].
    lcg_from_bow : float
        CoG distance aft of the bow tip [m].
    panel_size : float, optional
        Largest panel edge [m] (see :func:`capsule_mesh`).
    name : str, optional
        Body name.
    roll : bool, optional
        Also add the dof ``"Roll"``: a rotation about ``+x`` (the hull axis direction)
        through the centre of gravity.
    allow_sphere : bool, optional
        Accept ``length == diameter`` (a sphere), for validation runs; the hull rule is
        ``diameter < length``, the configuration's.

    Returns
    -------
    capytaine.FloatingBody
        Body whose dof ``"Pitch"`` is a rotation about ``+y`` through
        the centre of gravity (:func:`centre_of_gravity`), with ``"Roll"`` about ``+x``
        if asked; the CoG is also stored as ``center_of_mass``.
    """
    cpt = import_capytaine()
    check_geometry(length, diameter, submergence, allow_sphere=allow_sphere)
    mesh = capsule_mesh(length, diameter, submergence, panel_size=panel_size)
    cog = centre_of_gravity(length, diameter, submergence, vcg_from_top, lcg_from_bow)
    body = cpt.FloatingBody(mesh=mesh, center_of_mass=cog, name=name)
    body.add_rotation_dof(rotation_center=cog, direction=(0.0, 1.0, 0.0), name=PITCH)
    if roll:
        body.add_rotation_dof(rotation_center=cog, direction=(1.0, 0.0, 0.0), name=ROLL)
    return body
