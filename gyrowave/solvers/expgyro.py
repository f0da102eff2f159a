"""exprk4g: the exponential Runge-Kutta step with the gyroscopic block as its linear part.

exprk4 (:mod:`gyrowave.solvers.expint`) integrates only the PTO damping exactly: its linear
part is L = -lambda on beta_dot, lambda = B_g / J. The explicit part N = f - L y then still
carries the gyroscopic coupling of the precession equation, s h sin(beta) phi_dot / J
(about 2 500 1/s at 40 000 rpm), which is as stiff as the damping; at the stiff corner the
method's order drops from four to about two.

Here the linear part is the Jacobian of the model's vector field at the gimbal's rest
(phi_dot = beta_dot = 0, beta = pi/2), restricted to the block of the state slots
:data:`BLOCK` and taken by forward-mode autodiff of
:func:`gyrowave.physics.model.vector_field` itself (no second copy of the equations). For
the (phi_dot, beta_dot) block of the 1-DOF model

    L = [[-B55 / M,       h / M ],
         [ s h / J,  -B_g / J   ]],

the damping and the gyroscopic coupling together; N = f - L y keeps what is nonlinear in the
excursion (s h (sin beta - 1) phi_dot / J, the restoring torque, the wave) and is mild.
L is constant over a trajectory (one per lane), so its phi-functions, 2 x 2 matrices at
h L and h L / 2, are computed once per trajectory, by one matrix exponential of an
augmented matrix (:func:`phi_matrices`), and each step costs what an exprk4 step costs
(five right-hand sides) plus 2 x 2 products instead of scalar ones for the block.

The scheme is exprk4's: Hochbruck & Ostermann's five stages of stiff order four (SIAM J.
Numer. Anal. 43, 2005, eq. 5.19), its tableau (:func:`gyrowave.solvers.expint.coefficients`)
evaluated at matrix arguments; every slot outside the block takes the classical RK4
weights, as in exprk4. The loop, the window's reductions and the exact states at the
window's marks are exprk4's too (:func:`gyrowave.solvers.expint.integrate`, with this
module's :func:`stepper`). docs/theory.md section 7 and benchmarks/README.md ("Accuracy
of the default") have the measured order and errors.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg

from ..physics.model import BETA_DOT, ModelParams, initial_state, vector_field
from . import expint

# The state slots whose block of the rest Jacobian is the linear part: phi_dot, beta,
# beta_dot (the (phi_dot, beta_dot) block alone leaves beta' = beta_dot explicit, and beta
# and every quadrature then inherit the stiff stages' defects: order 2.3 at the stiff corner)
BLOCK = (1, 2, BETA_DOT)
SOLVER = "exprk4g"


def rest_jacobian(mp: ModelParams, block: tuple[int, ...] = BLOCK):
    """The Jacobian of the vector field with respect to the ``block`` slots at rest
    (:func:`gyrowave.physics.model.initial_state`: phi_dot = beta_dot = 0, beta = pi/2),
    restricted to the block's rows: a (k, k) array [1/s] (one trajectory; vmap over ``mp``).

    The gimbal friction's Coulomb part tau_f tanh(beta_dot / w) is left out (its slope at
    rest, tau_f / w, holds only within w of rest); its viscous part b_f is linear and in.
    The first-order form integrates no beta_dot: its slot's row and column are zero."""
    if mp.loss.friction:
        mp = eqx.tree_at(lambda m: m.loss.friction_coulomb, mp,
                         jnp.zeros_like(mp.loss.friction_coulomb))
    y0 = initial_state(mp)
    idx = jnp.asarray(block)

    def f_block(x):
        return vector_field(0.0, y0.at[idx].set(x), mp)[idx]

    jac = jax.jacfwd(f_block)(y0[idx])
    if mp.first_order:  # slot 3 is held at 0 and its derivative is 0
        keep = jnp.asarray([b != BETA_DOT for b in block], dtype=jac.dtype)
        jac = jac * keep[:, None] * keep[None, :]
    return jac


def phi_matrices(z):
    """(e^Z, phi_1(Z), phi_2(Z), phi_3(Z)) of a square matrix Z (k, k), phi_k(Z) = sum_j
    Z^j / (j + k)!: the top block row of the exponential of the augmented matrix
    [[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]] (Saad 1992; scaling and
    squaring with a Pade approximant, :func:`jax.scipy.linalg.expm`). Valid for every Z,
    Z = 0 included (then I, I, I/2, I/6)."""
    k = z.shape[-1]
    eye = jnp.eye(k, dtype=z.dtype)
    zero = jnp.zeros_like(z)
    aug = jnp.block([[z, eye, zero, zero], [zero, zero, eye, zero],
                     [zero, zero, zero, eye], [zero, zero, zero, zero]])
    e = jax.scipy.linalg.expm(aug)
    return tuple(e[:k, j * k:(j + 1) * k] for j in range(4))


def _explicit():
    # exprk4's tableau at Z = 0: a classical RK4, as Python floats (XLA folds them)
    phi0 = tuple(1.0 / math.factorial(k) for k in (1, 2, 3))
    return expint.coefficients(phi0, phi0)


def _zero(w) -> bool:
    return isinstance(w, float) and w == 0.0


def block_stepper(rhs, lin, n_state: int, h, block: tuple[int, ...] = BLOCK,
                  linear: tuple[int, ...] = ()):
    """One step of length ``h`` [s] (traced allowed) of the scheme for the explicit part
    ``rhs(t, y)`` (N = f - L y, a list of components) with the linear part ``lin`` (k, k)
    on the ``block`` slots: ``step(y, t)`` on the tuple of components. ``linear``: block
    slots whose equation is wholly in L (N = 0 there: their products are skipped)."""
    ea, eb = _explicit()
    big, half = phi_matrices(h * lin), phi_matrices(0.5 * h * lin)
    sa, sb = expint.coefficients(big[1:], half[1:])
    e_node = {0.5: half[0], 1.0: big[0]}
    pos = {m: i for i, m in enumerate(block)}
    k = len(block)

    def entries(w):  # h W as k x k lane scalars; None for a zero weight
        return None if _zero(w) else [[h * w[r, c] for c in range(k)] for r in range(k)]

    hsa = [[entries(w) for w in row] for row in sa]
    hsb = [entries(w) for w in sb]
    hea = [[None if _zero(w) else h * w for w in row] for row in ea]
    heb = [None if _zero(w) else h * w for w in eb]
    ex = {c: [[e[r, q] for q in range(k)] for r in range(k)] for c, e in e_node.items()}

    def combine(y, ci, coeff_e, coeff_s, ns):
        out = []
        for m in range(n_state):
            if m in pos:  # e^{c Z} y + sum_j h A_j N_j over the block
                r = pos[m]
                acc = sum(ex[ci][r][q] * y[block[q]] for q in range(k))
                for j, n_j in enumerate(ns):
                    w = coeff_s[j]
                    if w is not None:
                        acc = acc + sum(w[r][q] * n_j[block[q]] for q in range(k)
                                        if block[q] not in linear)
            else:
                acc = y[m]
                for j, n_j in enumerate(ns):
                    if coeff_e[j] is not None:
                        acc = acc + coeff_e[j] * n_j[m]
            out.append(acc)
        return tuple(out)

    def step(y, t):
        ns = []
        for i, ci in enumerate(expint.NODES):
            u = y if i == 0 else combine(y, ci, hea[i], hsa[i], ns)
            ns.append(rhs(t + ci * h, u))
        return combine(y, 1.0, heb, hsb, ns)

    return step


def stepper(mp: ModelParams, n_state: int, passive, block: tuple[int, ...] = BLOCK):
    """The step maker :func:`gyrowave.solvers.expint.integrate` takes (``stepper=``): the
    linear part :func:`rest_jacobian` on ``block``, N = f - L y, and ``make(h)`` returning
    :func:`block_stepper`'s step. ``passive``: as there (slots that carry no tangent)."""
    lin = rest_jacobian(mp, block)
    k = len(block)
    # beta' = beta_dot is linear (the second-order forms): wholly in L, its row of the
    # Jacobian exactly (0, ..., 1 at beta_dot), N = 0 there
    linear = (2,) if not mp.first_order and 2 in block and BETA_DOT in block else ()

    # L's entries as lane arrays, taken once here: outside the loop (slices of the (k, k)
    # matrices inside it were strided reads at every stage)
    entry = [[lin[r, q] for q in range(k)] for r in range(k)]

    def rhs(t, y):
        f = vector_field(t, jnp.stack(y), mp)
        out = [f[i] for i in range(n_state)]
        for r, m in enumerate(block):
            out[m] = (jnp.zeros_like(out[m]) if m in linear else
                      out[m] - sum(entry[r][q] * y[block[q]] for q in range(k)))
        return [jax.lax.stop_gradient(o) if m in (passive or ()) else o
                for m, o in enumerate(out)]

    def make(h):
        return block_stepper(rhs, lin, n_state, h, block, linear)

    return make
