"""Radiation with memory: a state-space fit of the Cummins equation's radiation kernel.

Offline numpy/scipy only (no JAX): the fit is done once per hydrodynamic table, and the
realisation (a few real matrices) is what a time-domain solve integrates.

The Cummins equation of the pitch mode is::

    (I55 + A_inf) phi'' + int_0^t K(t - tau) phi'(tau) dtau + C55 phi = M(t) + ...

with the retardation (impulse response) function ``K(t)`` [N m s / s = N m] (per rad/s of
pitch rate) and the infinite-frequency added mass ``A_inf`` [kg m^2]. Ogilvie's relations
tie them to the frequency-domain coefficients::

    B(w) = int_0^inf K(t) cos(w t) dt,          K(t) = (2/pi) int_0^inf B(w) cos(w t) dw,
    A(w) = A_inf - (1/w) int_0^inf K(t) sin(w t) dt,

so the kernel's transfer function (Fourier transform, ``exp(-i w t)`` convention) is::

    K(jw) = int_0^inf K(t) exp(-j w t) dt = B(w) + j w (A(w) - A_inf),

hence ``B(w) = Re K(jw)`` and ``A(w) = A_inf + Im K(jw) / w``. These two are what
:func:`fit_radiation` compares with the table (its R^2 on A and on B).

The fit (frequency-domain identification, Perez and Fossen 2009, "A MATLAB toolbox for
parametric identification of radiation-force models of ships and offshore structures",
MIC 30(1); the MSS toolbox's FDIRadMod). ``K(s) = s N(s) / D(s)`` with ``D`` monic of
degree ``n`` (the order) and ``N`` of degree ``n - 2``:

* ``K(0) = 0`` exactly (the factor ``s``: a constant pitch rate radiates nothing);
* strictly proper, relative degree 1 (``K(s) ~ c / s`` as ``s -> inf``, so ``K(t = 0)``
  is finite and ``A(w) -> A_inf``);
* the coefficients by iterative linear least squares: Levy's linearisation
  ``min sum |W (s N(s) - K D(s))|^2`` first, then Sanathanan-Koerner iterations weighting
  each frequency by ``W / |D_prev(jw)|`` so that the minimised residual tends to the
  weighted output error ``sum W^2 |s N / D - K|^2``; frequencies are scaled by the table's
  highest one and ``K`` by its largest modulus for conditioning;
* the weight ``W = w_max / w``: the fit is of ``K / (jw) = A - A_inf - j B / w``, so an
  added-mass error counts the same at every frequency (unweighted, it counts as
  ``w dA``, and the low frequencies, where the power is sensitive to A, were fitted
  loosely: the order-4 fit's regular-wave power was 1 % off at 1 rad/s);
* stability: the roots of ``D`` with a non-negative real part are reflected into the left
  half-plane (``p -> -conj(p)``, and a root on the axis moved to ``-1e-6`` of the scale);
* passivity enforced: with ``D`` fixed the numerator is refitted by weighted least squares
  under ``Re K(jw_g) >= 0`` at every point of :func:`passivity_grid` (linear in N: a
  least-distance programme solved exactly by non-negative least squares,
  :func:`_refit_numerator`), the unconstrained minimum where it is passive already
  (``enforce_passivity=False``: unconstrained, a non-passive order refused);
* the order is raised from ``min_order`` (2) until R^2 >= ``r2_target`` (:data:`R2_TARGET`
  = 0.999) on both A and B over the table's frequencies and the fit is passive, or up to
  ``max_order`` (default :data:`MAX_ORDER` = 12); beyond it a :class:`RadiationFitError`
  names every order tried with its R^2 and its passivity.

R^2 of a column ``y`` (A or B at the table's frequencies) against its fit ``f``:
``1 - sum (y - f)^2 / sum (y - mean y)^2``.

Passivity: the radiation force cannot feed energy to the body, ``Re K(jw) = B(w) >= 0`` for
every ``w``. It is checked on a fine grid, :func:`passivity_grid` (4000 log-spaced points
from ``w_min / 100`` to ``100 w_max`` plus the table's frequencies); ``min Re K`` below
``-passivity_tol * max B`` (default ``passivity_tol`` = 1e-9, round-off) is non-passive.

The realisation (:class:`RadiationFit`): ``x' = A_r x + B_r phi'``, radiation moment
``mu = C_r x`` (no feed-through: strictly proper), from the controllable companion form of
``s N / D`` (``scipy.signal.tf2ss``), balanced by the square-root method (Laub; the
controllability and observability Gramians from two Lyapunov equations, equal and diagonal
in the new coordinates, the Hankel singular values on the diagonal), then in real modal
form (:func:`_modal`: ``A_r`` block diagonal, one ``[[sigma, w], [-w, sigma]]`` block per
pole pair, each block's ``B_r`` and ``C_r`` of equal norms; ``RadiationFit.blocks``). The
companion form's entries grow like the powers of the poles; the modal one's are the poles,
and the solve's ``A_r x`` skips the zeros outside the blocks (2n products, not n^2).
``K(jw) = C_r (jw I - A_r)^{-1} B_r`` and ``K(t) = C_r exp(A_r t) B_r``.

Units: omega [rad/s], A and A_inf [kg m^2], B [N m s], K(jw) [N m s], K(t) [N m]
(moment per rad/s of pitch rate per second), t [s].
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import linalg, optimize, signal, special

__all__ = [
    "MAX_ORDER",
    "R2_TARGET",
    "RadiationFit",
    "RadiationFitError",
    "fit_radiation",
    "impulse_response_from_damping",
    "passivity_grid",
    "r_squared",
    "default_a_inf",
]

#: Highest order :func:`fit_radiation` tries by default (the cap).
MAX_ORDER = 12

#: The R^2 on both A and B that :func:`fit_radiation` requires by default (module docstring:
#: 0.99 let an order-4 fit through whose power was 1.2 % off in the wave band).
R2_TARGET = 0.999

#: The shipped table's provenance, where its A_inf is (key ``infinite_frequency``).
_TABLE_JSON = Path(__file__).resolve().parents[1] / "data" / "hydro_default.json"


class RadiationFitError(ValueError):
    """The rational fit does not meet its target (R^2, stability or passivity)."""


def r_squared(y, f) -> float:
    """Coefficient of determination ``1 - sum (y - f)^2 / sum (y - mean y)^2`` (unitless)."""
    y = np.asarray(y, dtype=float)
    f = np.asarray(f, dtype=float)
    ss = float(np.sum((y - y.mean()) ** 2))
    if ss == 0.0:
        raise ValueError("R^2 is undefined for a constant column")
    return 1.0 - float(np.sum((y - f) ** 2)) / ss


def passivity_grid(omega) -> np.ndarray:
    """Frequencies [rad/s] where passivity is checked: 4000 log-spaced points from
    ``min(omega) / 100`` to ``100 max(omega)``, and the given ``omega`` themselves."""
    omega = np.asarray(omega, dtype=float)
    fine = np.geomspace(omega.min() / 100.0, omega.max() * 100.0, 4000)
    return np.union1d(fine, omega)


def default_a_inf() -> dict:
    """The shipped table's A_inf (the one place it is read): ``a_inf_kg_m2`` (pitch, about
    the CoG) [kg m^2], ``roll_a_inf_kg_m2`` [kg m^2], ``est_remaining_rel_error`` (of the
    pitch value) and ``record``, the convergence record of
    ``gyrowave/data/hydro_default.json`` (key ``infinite_frequency``): Capytaine's omega =
    inf radiation problem on the table's three meshes and its check mesh, Richardson-
    extrapolated like every other number of the table (``tools/make_hydro_table.py``)."""
    rec = json.loads(_TABLE_JSON.read_text())["infinite_frequency"]
    return {"a_inf_kg_m2": float(rec["A55"]["value_kg_m2"]),
            "roll_a_inf_kg_m2": float(rec["A44"]["value_kg_m2"]),
            "est_remaining_rel_error": float(rec["A55"]["est_remaining_rel_error"]),
            "source": "gyrowave/data/hydro_default.json (infinite_frequency)",
            "record": rec}


@dataclass(frozen=True)
class RadiationFit:
    """A fitted radiation kernel ``K(s) = s N(s) / D(s)`` and its state-space realisation.

    Attributes
    ----------
    order : int
        Degree of ``D`` = number of states.
    numerator, denominator : numpy.ndarray
        Coefficients of ``s N(s)`` and of the monic ``D(s)``, highest power first
        (``numpy.polyval`` order), in [rad/s] units of ``s``; ``K(s)`` in [N m s].
    a_inf : float
        Infinite-frequency added mass used by the fit [kg m^2].
    A, B, C : numpy.ndarray
        Realisation in real modal form (module docstring), shapes (n, n), (n, 1), (1, n):
        ``x' = A x + B phi'``, ``mu = C x`` [N m].
    poles : numpy.ndarray
        Eigenvalues of ``A`` [rad/s], all with negative real parts.
    r2_added_mass, r2_damping : float
        R^2 of the fitted A(w) and B(w) at the table's frequencies.
    min_real_part, min_real_part_omega : float
        ``min Re K(jw)`` [N m s] on :func:`passivity_grid` and where [rad/s].
    omega : numpy.ndarray
        The fitted frequencies [rad/s].
    history : tuple
        ``(order, r2_added_mass, r2_damping, min_real_part, passive)`` of every order tried.
    blocks : tuple
        Sizes of the diagonal blocks of ``A`` (the real modal form: 2 per pole pair, 1 per
        real pole; ``A`` is zero outside them), or () where ``A`` is the dense balanced form.
    """

    order: int
    numerator: np.ndarray
    denominator: np.ndarray
    a_inf: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    poles: np.ndarray
    r2_added_mass: float
    r2_damping: float
    min_real_part: float
    min_real_part_omega: float
    omega: np.ndarray = field(repr=False)
    history: tuple = ()
    blocks: tuple = ()

    def transfer(self, omega) -> np.ndarray:
        """``K(jw) = C (jw I - A)^{-1} B`` [N m s] from the realisation, at ``omega`` [rad/s]."""
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        n = self.order
        eye = np.eye(n)
        out = np.array([(self.C @ np.linalg.solve(1j * wi * eye - self.A, self.B))[0, 0]
                        for wi in w])
        return out.reshape(np.shape(omega))

    def added_mass(self, omega) -> np.ndarray:
        """Fitted ``A(w) = A_inf + Im K(jw) / w`` [kg m^2] at ``omega`` [rad/s] (> 0)."""
        w = np.asarray(omega, dtype=float)
        return self.a_inf + self.transfer(w).imag / w

    def damping(self, omega) -> np.ndarray:
        """Fitted ``B(w) = Re K(jw)`` [N m s] at ``omega`` [rad/s]."""
        return self.transfer(omega).real

    def impulse_response(self, t) -> np.ndarray:
        """``K(t) = C exp(A t) B`` [N m] at times ``t`` [s] (>= 0)."""
        t_in = np.asarray(t, dtype=float)
        t = np.atleast_1d(t_in)
        if np.any(t < 0) or not np.all(np.isfinite(t)):
            raise ValueError("t must be finite and >= 0 [s]")
        # Diagonalise once: the poles of a fitted (generic) rational function are distinct;
        # where the eigenvectors are ill-conditioned, use the matrix exponential instead.
        lam, v = np.linalg.eig(self.A)
        if np.linalg.cond(v) < 1e8:
            cv = (self.C @ v)[0]
            vb = np.linalg.solve(v, self.B)[:, 0]
            k = (np.exp(np.outer(t, lam)) @ (cv * vb)).real
        else:
            k = np.array([(self.C @ linalg.expm(self.A * ti) @ self.B)[0, 0] for ti in t])
        return k.reshape(t_in.shape)

    def summary(self) -> dict:
        """Order, R^2, poles [rad/s] and passivity, as plain JSON-able values."""
        return {
            "order": self.order,
            "a_inf_kg_m2": self.a_inf,
            "r2_added_mass": self.r2_added_mass,
            "r2_damping": self.r2_damping,
            "poles_rad_s": [[float(p.real), float(p.imag)] for p in self.poles],
            "min_re_K_N_m_s": self.min_real_part,
            "min_re_K_at_rad_s": self.min_real_part_omega,
            "omega_range_rad_s": [float(self.omega[0]), float(self.omega[-1])],
        }


def _check_inputs(omega, added_mass, damping, a_inf):
    omega = np.asarray(omega, dtype=float)
    added_mass = np.asarray(added_mass, dtype=float)
    damping = np.asarray(damping, dtype=float)
    if omega.ndim != 1 or omega.size < 4:
        raise ValueError(f"omega must be a 1-D array of at least 4 frequencies, got shape "
                         f"{omega.shape}")
    if added_mass.shape != omega.shape or damping.shape != omega.shape:
        raise ValueError(f"added_mass {added_mass.shape} and damping {damping.shape} must "
                         f"have omega's shape {omega.shape}")
    if not (np.all(omega > 0) and np.all(np.diff(omega) > 0)):
        raise ValueError("omega must be positive and strictly increasing [rad/s]")
    if not (np.all(np.isfinite(added_mass)) and np.all(np.isfinite(damping))):
        raise ValueError("added_mass and damping must be finite")
    if not np.isfinite(a_inf):
        raise ValueError(f"a_inf must be finite [kg m^2], got {a_inf}")
    return omega, added_mass, damping, float(a_inf)


def _refit_numerator(s, k, den, n_num, weight, s_grid):
    """Weighted least-squares ``N`` (degree ``n_num - 1``, ascending coefficients) of
    ``s N(s) / D(s) ~ k`` for a fixed ``D``, with ``Re K >= 0`` at ``s_grid`` (passivity).

    With ``D`` fixed, ``K`` is linear in ``N``, so this is a least-squares problem under
    linear inequality constraints. With ``M = Q R`` (the weighted columns) and
    ``z = R c - Q^T r`` it is least-distance programming, ``min |z|`` subject to
    ``E z >= f`` (``E = G R^-1``, ``f = -E Q^T r``, ``G`` the rows of ``Re K`` at the grid),
    solved exactly by non-negative least squares (Lawson and Hanson 1974, ch. 23): the
    unconstrained solution where it is passive already, else the closest passive one."""
    d = np.polyval(den, s)
    m = np.stack([weight * s ** (j + 1) / d for j in range(n_num)], axis=1)
    mat = np.concatenate([m.real, m.imag])
    rhs = np.concatenate([(weight * k).real, (weight * k).imag])
    q, r = np.linalg.qr(mat)
    qr = q.T @ rhs
    dg = np.polyval(den, s_grid)
    g = np.stack([(s_grid ** (j + 1) / dg).real for j in range(n_num)], axis=1)
    e = linalg.solve_triangular(r, g.T, trans="T").T
    f = -e @ qr
    if s_grid.size == 0 or np.all(f <= 0):  # no constraint, or z = 0 (unconstrained) passive
        return linalg.solve_triangular(r, qr)
    ee = np.concatenate([e.T, f[None, :]])
    target = np.zeros(n_num + 1)
    target[-1] = 1.0
    u, _ = optimize.nnls(ee, target, maxiter=50 * ee.shape[1])
    res = ee @ u - target
    if abs(res[-1]) < 1e-14:  # pragma: no cover - the constraints admit N = 0 (K = 0)
        raise RadiationFitError("the passivity constraints of the numerator are inconsistent")
    z = -res[:n_num] / res[-1]
    return linalg.solve_triangular(r, z + qr)


def _fit_order(s, k, n, iterations, user_weight, s_grid):
    """SK fit in scaled variables, each frequency weighted by ``user_weight`` (the module
    docstring's 1 / omega); returns (numerator of s N, monic denominator), descending."""
    n_num = n - 1  # N has degree n - 2: n - 1 coefficients
    weight = user_weight
    den = None
    for _ in range(iterations):
        # Unknowns: N's coefficients (ascending, n_num), D's d_0..d_{n-1}; D monic.
        cols = [weight * s ** (j + 1) for j in range(n_num)]
        cols += [-weight * k * s ** j for j in range(n)]
        m = np.stack(cols, axis=1)
        rhs = weight * k * s ** n
        mat = np.concatenate([m.real, m.imag])
        b = np.concatenate([rhs.real, rhs.imag])
        scale = np.linalg.norm(mat, axis=0)
        scale[scale == 0] = 1.0
        coef, *_ = np.linalg.lstsq(mat / scale, b, rcond=None)
        coef = coef / scale
        new_den = np.concatenate([[1.0], coef[n_num:][::-1]])
        if den is not None and np.allclose(new_den, den, rtol=1e-10, atol=1e-12):
            den = new_den
            break
        den = new_den
        weight = user_weight / np.abs(np.polyval(den, s))
    # Stability: reflect the roots in the closed right half-plane, then refit N.
    roots = np.roots(den)
    unstable = roots.real >= 0
    if np.any(unstable):
        roots = np.where(unstable, -np.abs(roots.real) + 1j * roots.imag, roots)
        roots = np.where(roots.real == 0, -1e-6 + 1j * roots.imag, roots)
        den = np.real_if_close(np.poly(roots), tol=1e6).real
    num_asc = _refit_numerator(s, k, den, n_num, user_weight, s_grid)
    num = np.concatenate([num_asc[::-1], [0.0]])  # s N(s), descending, zero constant term
    return num, den


def _unscale(num, den, w_scale, k_scale):
    """Coefficients of K in the scaled variable s~ = s / w_scale -> in s [rad/s]."""
    n = den.size - 1
    powers = np.arange(n, -1, -1)  # power of s~ of each descending coefficient
    den_s = den * w_scale ** (n - powers)  # multiplied through by w_scale^n: stays monic
    num_pad = np.concatenate([np.zeros(den.size - num.size), num])
    num_s = k_scale * num_pad * w_scale ** (n - powers)
    return np.trim_zeros(num_s, "f"), den_s


def _balance(a, b, c):
    """Square-root balanced realisation of a stable, minimal (a, b, c)."""
    wc = linalg.solve_continuous_lyapunov(a, -b @ b.T)
    wo = linalg.solve_continuous_lyapunov(a.T, -c.T @ c)
    lc = linalg.cholesky((wc + wc.T) / 2, lower=True)
    lo = linalg.cholesky((wo + wo.T) / 2, lower=True)
    u, hsv, vt = linalg.svd(lo.T @ lc)
    root = 1.0 / np.sqrt(hsv)
    t = lc @ vt.T * root
    t_inv = (root[:, None] * u.T) @ lo.T
    return t_inv @ a @ t, t_inv @ b, c @ t


def _modal(a, b, c):
    """Real modal form of a stable (a, b, c) with distinct poles: ``a`` block diagonal, a
    2 x 2 block ``[[sigma, w], [-w, sigma]]`` per pole pair ``sigma +- j w`` (ordered by
    modulus) and a 1 x 1 block per real pole, each block's states scaled so that its rows
    of ``b`` and columns of ``c`` have equal norms. Returns (a, b, c, block sizes), or
    None where the eigenvectors are ill-conditioned (cond > 1e8: keep the balanced form)."""
    lam, v = linalg.eig(a)
    scale = np.abs(lam).max()
    real = np.abs(lam.imag) <= 1e-12 * scale
    pairs = np.flatnonzero(~real & (lam.imag > 0))
    cols, blocks = [], []
    for i in pairs[np.argsort(np.abs(lam[pairs]))]:
        cols += [v[:, i].real, v[:, i].imag]
        blocks.append(2)
    for i in np.flatnonzero(real)[np.argsort(np.abs(lam[real]))]:
        cols.append(v[:, i].real)
        blocks.append(1)
    t = np.column_stack(cols)
    if sum(blocks) != a.shape[0] or np.linalg.cond(t) > 1e8:
        return None
    t_inv = np.linalg.inv(t)
    am, bm, cm = t_inv @ a @ t, t_inv @ b, c @ t
    mask = np.zeros_like(am, dtype=bool)
    lo = 0
    for size in blocks:
        hi = lo + size
        d = np.sqrt(np.linalg.norm(bm[lo:hi]) / np.linalg.norm(cm[:, lo:hi]))
        bm[lo:hi] /= d
        cm[:, lo:hi] *= d
        mask[lo:hi, lo:hi] = True
        lo = hi
    if np.abs(am[~mask]).max(initial=0.0) > 1e-9 * scale:  # pragma: no cover - distinct poles
        return None
    am[~mask] = 0.0
    return am, bm, cm, tuple(blocks)


def _realise(num, den):
    """(a, b, c, blocks): the controllable companion form of ``num / den``, balanced, then
    in real modal form (:func:`_modal`; ``blocks`` = () where it stays balanced)."""
    a, b, c, d = signal.tf2ss(num, den)
    if np.any(np.abs(d) > 0):  # pragma: no cover - s N / D is strictly proper by construction
        raise RadiationFitError("the fitted kernel is not strictly proper")
    try:
        a, b, c = _balance(a, b, c)
    except linalg.LinAlgError as exc:
        raise RadiationFitError(f"the order-{den.size - 1} fit cannot be balanced (not "
                                f"minimal or not stable: {exc})") from exc
    modal = _modal(a, b, c)
    return (a, b, c, ()) if modal is None else modal


def fit_radiation(omega, added_mass, damping, a_inf, *, r2_target=R2_TARGET, min_order=2,
                  max_order=MAX_ORDER, iterations=50, passivity_tol=1e-9,
                  enforce_passivity=True) -> RadiationFit:
    """Fit ``K(jw) = B(w) + jw (A(w) - A_inf)`` by ``s N(s) / D(s)`` (module docstring).

    Parameters
    ----------
    omega : array_like
        Table frequencies [rad/s], positive and strictly increasing.
    added_mass, damping : array_like
        A(w) [kg m^2] and B(w) [N m s] at ``omega``.
    a_inf : float
        Infinite-frequency added mass A_inf [kg m^2].
    r2_target : float
        R^2 both A and B must reach (default :data:`R2_TARGET`, 0.999), in (0, 1].
    min_order, max_order : int
        First and last order tried (2 and :data:`MAX_ORDER`).
    iterations : int
        Maximum Sanathanan-Koerner iterations per order.
    passivity_tol : float
        ``min Re K >= -passivity_tol * max |B|`` on :func:`passivity_grid` is passive.
    enforce_passivity : bool
        Fit each order's numerator under ``Re K >= 0`` on :func:`passivity_grid` (the
        default; module docstring); False: unconstrained, a non-passive order is refused.

    Returns
    -------
    RadiationFit
        The lowest order meeting the target that is stable and passive.

    Raises
    ------
    RadiationFitError
        No order up to ``max_order`` meets R^2 >= ``r2_target`` on A and B while being
        passive; the message lists each order's R^2 (A, B) and its ``min Re K`` and where.
    """
    omega, added_mass, damping, a_inf = _check_inputs(omega, added_mass, damping, a_inf)
    if not (0 < r2_target <= 1):
        raise ValueError(f"r2_target must be in (0, 1], got {r2_target}")
    if not (2 <= int(min_order) <= int(max_order)):
        raise ValueError(f"orders must satisfy 2 <= min_order <= max_order, got "
                         f"{min_order}, {max_order}")
    k = damping + 1j * omega * (added_mass - a_inf)
    w_scale = float(omega.max())
    k_scale = float(np.abs(k).max())
    s = 1j * omega / w_scale
    grid = passivity_grid(omega)
    s_grid = 1j * grid / w_scale if enforce_passivity else np.zeros(0, complex)
    weight = w_scale / omega  # fit K / (j omega): A - A_inf and B / omega alike (docstring)
    b_max = float(np.abs(damping).max())
    history = []
    for n in range(int(min_order), int(max_order) + 1):
        num_t, den_t = _fit_order(s, k / k_scale, n, int(iterations), weight, s_grid)
        num, den = _unscale(num_t, den_t, w_scale, k_scale)
        try:
            a_r, b_r, c_r, blocks = _realise(num, den)
        except RadiationFitError as exc:
            history.append((n, float("nan"), float("nan"), float("nan"), False, str(exc)))
            continue
        kj = np.polyval(num, 1j * omega) / np.polyval(den, 1j * omega)
        r2a = r_squared(added_mass, a_inf + kj.imag / omega)
        r2b = r_squared(damping, kj.real)
        re_grid = (np.polyval(num, 1j * grid) / np.polyval(den, 1j * grid)).real
        i_min = int(np.argmin(re_grid))
        passive = bool(re_grid[i_min] >= -passivity_tol * b_max)
        history.append((n, r2a, r2b, float(re_grid[i_min]), passive, float(grid[i_min])))
        if r2a >= r2_target and r2b >= r2_target and passive:
            poles = np.linalg.eigvals(a_r)
            poles = poles[np.argsort(poles.imag)]
            return RadiationFit(
                order=n, numerator=num, denominator=den, a_inf=a_inf, A=a_r, B=b_r, C=c_r,
                poles=poles, r2_added_mass=r2a, r2_damping=r2b,
                min_real_part=float(re_grid[i_min]), min_real_part_omega=float(grid[i_min]),
                omega=omega, history=tuple(h[:5] for h in history), blocks=blocks)
    lines = []
    for h in history:
        if isinstance(h[5], str):
            lines.append(f"  order {h[0]}: {h[5]}")
        else:
            lines.append(f"  order {h[0]}: R^2(A) = {h[1]:.5f}, R^2(B) = {h[2]:.5f}, "
                         f"min Re K = {h[3]:.3g} N m s at {h[5]:.4g} rad/s"
                         f"{'' if h[4] else ' (NOT passive)'}")
    raise RadiationFitError(
        f"no radiation fit of order {min_order} to {max_order} reaches R^2 >= {r2_target} on "
        f"both A and B while passive (Re K >= -{passivity_tol:g} max B) over "
        f"{omega[0]:g} to {omega[-1]:g} rad/s:\n" + "\n".join(lines))


def _phi(x):
    """(sin x - x cos x) / x^2, stable near 0 (series x/3 - x^3/30 + x^5/840)."""
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    exact = (np.sin(xs) - xs * np.cos(xs)) / xs**2
    series = x / 3 - x**3 / 30 + x**5 / 840
    return np.where(small, series, exact)


def impulse_response_from_damping(omega, damping, t, *, tail="inverse-square"):
    """``K(t) = (2/pi) int_0^inf B(w) cos(w t) dw`` [N m] from tabulated B [N m s].

    The integral of the piecewise-linear interpolant of B is computed exactly on every
    segment (a Filon-type rule: no error from the oscillation of ``cos w t``, whatever t),
    with B(0) = 0 joined linearly to the first tabulated value (K(0) = 0 means B(0) = 0).

    Beyond the last frequency ``w_N`` (the tail):

    * ``"inverse-square"`` (default): ``B(w) = B(w_N) (w_N / w)^2``, the decay of any
      strictly proper rational fit of relative degree 1 (``Re K(jw) ~ c / w^2``), integrated
      exactly: ``B_N w_N^2 [cos(w_N t) / w_N - t (pi/2 - Si(w_N t))]``. Its share at
      ``t = 0`` is ``(2/pi) B_N w_N``;
    * ``"none"``: B = 0 beyond ``w_N`` (truncation; Gibbs ripples at period 2 pi / w_N).

    The true B of a submerged hull decays faster (like ``exp(-2 k d)`` once the waves are
    short against the depth d), so the inverse-square tail overestimates the high-frequency
    content; a table that reaches B ~ 0 makes the choice immaterial.

    Parameters
    ----------
    omega : array_like
        Frequencies [rad/s], positive, strictly increasing.
    damping : array_like
        B(w) [N m s] at ``omega``.
    t : array_like
        Times [s], >= 0.
    tail : {"inverse-square", "none"}
        B beyond the last frequency (above; default ``"inverse-square"``).

    Returns
    -------
    numpy.ndarray
        K(t) [N m], shape of ``t``.
    """
    omega = np.asarray(omega, dtype=float)
    damping = np.asarray(damping, dtype=float)
    if tail not in ("inverse-square", "none"):
        raise ValueError(f"tail must be 'inverse-square' or 'none', got {tail!r}")
    if omega.ndim != 1 or omega.shape != damping.shape or omega.size < 2:
        raise ValueError("omega and damping must be 1-D arrays of the same length (>= 2)")
    if not (np.all(omega > 0) and np.all(np.diff(omega) > 0)):
        raise ValueError("omega must be positive and strictly increasing [rad/s]")
    t_arr = np.atleast_1d(np.asarray(t, dtype=float))
    if np.any(t_arr < 0) or not np.all(np.isfinite(t_arr)):
        raise ValueError("t must be finite and >= 0 [s]")
    w = np.concatenate([[0.0], omega])
    b = np.concatenate([[0.0], damping])
    h = np.diff(w)
    c = 0.5 * (w[1:] + w[:-1])
    fbar = 0.5 * (b[1:] + b[:-1])
    slope = np.diff(b) / h
    tt = t_arr[:, None]
    x = 0.5 * h[None, :] * tt
    # int_{c-h/2}^{c+h/2} (fbar + m (w - c)) cos(w t) dw
    #   = h fbar cos(c t) sinc(h t / 2) - 2 m sin(c t) (h/2)^2 phi(h t / 2)
    seg = (h * fbar * np.cos(c * tt) * np.sinc(x / np.pi)
           - 2.0 * slope * np.sin(c * tt) * (0.5 * h) ** 2 * _phi(x))
    total = seg.sum(axis=1)
    if tail == "inverse-square":
        wn, bn = omega[-1], damping[-1]
        si, _ = special.sici(wn * t_arr)
        total = total + bn * wn**2 * (np.cos(wn * t_arr) / wn - t_arr * (np.pi / 2 - si))
    return (2.0 / np.pi * total).reshape(np.shape(t))


def describe(summary: dict) -> list[str]:
    """A fit's :meth:`RadiationFit.summary` in words (order, R^2, poles, passivity): the
    lines ``gyrowave hydro export`` prints and writes into the exported table."""
    poles = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in summary["poles_rad_s"])
    lo, hi = summary["omega_range_rad_s"]
    return [f"radiation fit: order {summary['order']}, R^2(A) = {summary['r2_added_mass']:.5f}"
            f", R^2(B) = {summary['r2_damping']:.5f} on {lo:g} to {hi:g} rad/s, A_inf = "
            f"{summary['a_inf_kg_m2']:.4f} kg m^2",
            f"radiation fit poles [rad/s]: {poles}",
            f"radiation fit passivity: min Re K = {summary['min_re_K_N_m_s']:.3g} N m s at "
            f"{summary['min_re_K_at_rad_s']:.4g} rad/s"]


def fit_record(fit: RadiationFit) -> dict:
    """The fit as JSON-ready data: its :meth:`~RadiationFit.summary`, the order history
    and the realisation (A, B, C and K(s)'s polynomials), as ``gyrowave hydro export``
    stores it beside the table (``TABLE.radiation.json``)."""
    return {**fit.summary(), "history": [list(h) for h in fit.history],
            "realisation": {"A": fit.A.tolist(), "B": fit.B.ravel().tolist(),
                            "C": fit.C.ravel().tolist(), "blocks": list(fit.blocks),
                            "numerator": fit.numerator.tolist(),
                            "denominator": fit.denominator.tolist(),
                            "note": "x' = A x + B phi', radiation moment C x [N m]; K(s) = "
                                    "numerator(s) / denominator(s) [N m s], s in rad/s, "
                                    "highest power first"}}
