"""Linear solvers of Newton's systems J(y)·d = b for the line-contact residual (``Numerics.linear_solver``).

A solver is a small immutable object (:class:`LinearSolver`: :class:`ElasticLU`, :class:`SchurLU`,
:class:`DenseLU`; their names "elastic", "schur", "dense" are accepted as shorthands). Called with the
:class:`~ehl_jax.line_contact.model.Model`, the sliding speed v (m/s) and the optional θ-method step data, it returns
``(factor, solve)``: ``factor(y)`` builds the factorisation at the state y, and ``solve(f, rhs)`` applies it. The
schemes, and why "elastic" is the default, are described in :meth:`ehl_jax.line_contact.model.Model.linear_solver`.
"""

from __future__ import annotations

from typing import ClassVar

import jax
import jax.numpy as jnp

from .. import _config  # noqa: F401
from ._choice import _Choice, _choose
from .elasticity import elastic_operators


class LinearSolver(_Choice):
    """A factorisation scheme of the line-contact Jacobian. ``kernel_inverse``: whether it uses the inverse
    log-kernel operators (:func:`~ehl_jax.line_contact.elasticity.elastic_operators`), which the solvers then build
    once per grid pattern."""

    kernel_inverse: ClassVar[bool] = False

    def __call__(self, model, v, tr=None):
        """``(factor, solve)`` for the model at sliding speed v (m/s), with the θ-step data ``tr`` or None."""
        raise NotImplementedError


class ElasticLU(LinearSolver):
    """Eliminate the total pressure through the gap rows with the kernel inverse, then an (N+1)² LU (default)."""

    name: ClassVar[str] = "elastic"
    kernel_inverse: ClassVar[bool] = True

    def __call__(self, model, v, tr=None):
        return elastic_solver(model, v, tr)


class SchurLU(LinearSolver):
    """Eliminate the fluid pressure through the tridiagonal Reynolds block, then an (N+1)² LU."""

    name: ClassVar[str] = "schur"

    def __call__(self, model, v, tr=None):
        return schur_solver(model, v, tr)


class DenseLU(LinearSolver):
    """Partial-pivoting LU of the whole (2N+1)² Jacobian (the reference)."""

    name: ClassVar[str] = "dense"

    def __call__(self, model, v, tr=None):
        return dense_solver(model, v, tr)


def as_linear_solver(value) -> LinearSolver:
    """A :class:`LinearSolver` from itself or its name ("elastic", "schur", "dense")."""
    return _choose(LinearSolver, value, "Numerics.linear_solver")


def _thomas_t(lo, di, up, B):
    """Solve Aᵀ Z = B for the tridiagonal A (lo[i] = A[i, i−1], di, up[i] = A[i, i+1]) by the Thomas algorithm
    without pivoting (A must be diagonally dominant), sweeping over the rows of B (contiguous vectors)."""
    # Aᵀ has sub-diagonal up[i−1] and super-diagonal lo[i+1]
    sub = jnp.concatenate([jnp.zeros(1), up[:-1]])
    sup = jnp.concatenate([lo[1:], jnp.zeros(1)])

    def fwd(carry, inp):
        cp, zp = carry
        a, d, c_, r = inp
        inv = 1.0 / (d - a * cp)
        cn, zn = c_ * inv, (r - a * zp) * inv
        return (cn, zn), (cn, zn)

    _, (cs, zs) = jax.lax.scan(fwd, (jnp.zeros(()), jnp.zeros(B.shape[1])), (sub, di, sup, B))

    def bwd(yn, inp):
        c_, z = inp
        y = z - c_ * yn
        return y, y

    _, Z = jax.lax.scan(bwd, jnp.zeros(B.shape[1]), (cs, zs), reverse=True)
    return Z


def _inverse_permutation(perm):
    """argsort of a permutation, by one scatter (a sort costs ~10× more at 321)."""
    return jnp.zeros_like(perm).at[perm].set(jnp.arange(perm.shape[0], dtype=perm.dtype))


#: rows per block of the blocked triangular solves with the reduced LU factors (:func:`_lu_factors`), at most
#: TRI_BLOCKS_MAX blocks; below two blocks' rows (~160 unknowns) one trsm per triangle is faster
TRI_BLOCK_ROWS = 80
TRI_BLOCKS_MAX = 8


def tri_blocks(n: int) -> int:
    """Blocks of the triangular solves of an n×n LU (1: LAPACK's trsm on the whole triangles)."""
    return max(1, min(TRI_BLOCKS_MAX, n // TRI_BLOCK_ROWS))


def _edges(n: int, nb: int) -> list[int]:
    return [round(i * n / nb) for i in range(nb + 1)]


def _lu_factors(a):
    """LU factors of the reduced matrix ``a`` (P a = L U) as :func:`_lu_solve_t` reads them: the inverse row
    permutation and, from ~160 unknowns (:func:`tri_blocks`), the factors cut into diagonal blocks and the column
    panels above (U) and below (L) them, each a contiguous array. A solve is then one small triangular solve per
    block and factor and matrix-vector products with the panels: LAPACK's trsm packs its whole triangle for every
    call, which for one right-hand side at 321 unknowns costs ~30 µs per triangle, about three times the panels'
    products (``benchmarks/solver_parts.py``: 62 against 38 µs for both triangles, 219 against 105 at 641)."""
    lu, _, perm = jax.lax.linalg.lu(a)
    iperm = _inverse_permutation(perm)
    n = lu.shape[0]
    nb = tri_blocks(n)
    if nb == 1:
        return dict(lu=lu, iperm=iperm)
    e = _edges(n, nb)
    return dict(
        iperm=iperm,
        diag=tuple(lu[e[i] : e[i + 1], e[i] : e[i + 1]] for i in range(nb)),
        up=tuple(lu[: e[i], e[i] : e[i + 1]] for i in range(1, nb)),
        lo=tuple(lu[e[i + 1] :, e[i] : e[i + 1]] for i in range(nb - 1)),
    )


def _lu_solve_t(f, b):
    """x with aᵀx = b from :func:`_lu_factors` of a (P a = L U): Uᵀ Lᵀ P x = b, by block forward substitution
    with Uᵀ and block back substitution with Lᵀ; a gather, not a scatter, applies Pᵀ, so that JAX can transpose
    the solve (reverse mode)."""
    tri = jax.lax.linalg.triangular_solve
    if "lu" in f:
        x = tri(f["lu"], b[:, None], left_side=True, lower=False, transpose_a=True)
        x = tri(f["lu"], x, left_side=True, lower=True, unit_diagonal=True, transpose_a=True)
        return x[f["iperm"], 0]
    diag, up, lo = f["diag"], f["up"], f["lo"]
    nb = len(diag)
    e = [0]
    for d in diag:
        e.append(e[-1] + d.shape[0])
    w = []
    for i in range(nb):
        c = b[e[i] : e[i + 1]]
        if i:
            c = c - jnp.concatenate(w) @ up[i - 1]
        w.append(tri(diag[i], c[:, None], left_side=True, lower=False, transpose_a=True)[:, 0])
    w = jnp.concatenate(w)
    z = [None] * nb
    for i in reversed(range(nb)):
        c = w[e[i] : e[i + 1]]
        if i < nb - 1:
            c = c - jnp.concatenate(z[i + 1 :]) @ lo[i]
        z[i] = tri(diag[i], c[:, None], left_side=True, lower=True, unit_diagonal=True, transpose_a=True)[:, 0]
    return jnp.concatenate(z)[f["iperm"]]


def dense_solver(model, v, tr):
    """Partial-pivoting LU of the whole Jacobian (the reference)."""
    from ..solvers.newton import dense_lu

    factor_J, solve = dense_lu()

    def factor(y):
        return factor_J(model.jacobian(y, v, tr))

    return factor, solve


def schur_solver(model, v, tr):
    """Eliminate the fluid pressure through the tridiagonal Reynolds block, then an (N+1)² LU."""
    n, c = model.n, model.ct.case
    dx, pr = model.grid.dx, model.p_ref

    def tsolve(lo, di, up, rhs):  # (lower, diagonal, upper) with lo[i] = A[i, i−1], up[i] = A[i, i+1]
        lo = jnp.concatenate([jnp.zeros(1), lo[1:]])
        up = jnp.concatenate([up[:-1], jnp.zeros(1)])
        return jax.lax.linalg.tridiagonal_solve(lo, di, up, rhs)

    def band_mv(dl_diags, b_, x):  # J_rl @ x from its diagonals (J[i, i+o] = d_o[i])
        out = jnp.zeros_like(x)
        for o, d in zip(range(-b_, b_ + 1), dl_diags):
            out = out + d * jnp.roll(x, -o, axis=0)  # entries past the ends have d = 0
        return out

    def band_tmul(Z, dl_diags, b_):  # J_rlᵀ Z: row j = Σ_o d_o[j−o] Z[j−o, :] (row shifts of a padded copy)
        N = Z.shape[0]
        pad = ((b_, b_),) + ((0, 0),) * (Z.ndim - 1)
        Zp = jnp.pad(Z, pad)
        out = 0.0
        for o, d in zip(range(-b_, b_ + 1), dl_diags):
            dp = jnp.pad(d, (b_, b_))[b_ - o : b_ - o + N]
            out = out + Zp[b_ - o : b_ - o + N] * (dp[:, None] if Z.ndim > 1 else dp)
        return out

    b_ = model.num.couette.half_bandwidth

    def factor(y):
        B = model._blocks(y, v, tr)
        lo, di, up = B["rp"]
        # Z = Yᵀ = (∂R/∂P)⁻ᵀ Mᵀ and w = (∂R/∂P)⁻ᵀ a_p by one Thomas sweep over the rows (N + 1 right-hand sides;
        # ∂R/∂P is diagonally dominant — Poiseuille conductances plus the NCP weights — so no pivoting is needed,
        # and a row-wise scan is ~4× faster than LAPACK gtsv, whose inner loop strides across the columns)
        ap = pr * dx / c.load
        Zw = _thomas_t(lo, di, up, jnp.concatenate([model.M.T, ap[:, None]], axis=1))
        Z, w = Zw[:, :n], Zw[:, n]
        # the reduced matrix is assembled transposed (Sᵀ = diag + k/h (diag(∂p_c) Mᵀ − p_ref J_rlᵀ Z)) and
        # solved with trans = 1: no transposes of N×N arrays
        St = jnp.diag(B["dg"]) + B["kh"] * (B["dpc"][:, None] * model.M.T - pr * band_tmul(Z, B["dl"], b_))
        row = B["dpc"] * dx / c.load - band_tmul(w, B["dl"], b_)
        Rt = jnp.block([[St, row[:, None]], [-jnp.ones((1, n)), jnp.zeros((1, 1))]])
        return dict(**_lu_factors(Rt), Z=Z, w=w, rp=B["rp"], dl=B["dl"], kh=B["kh"])

    def solve(f, rhs):
        bg, br, bw = rhs[:n], rhs[n : 2 * n], rhs[2 * n]
        red = jnp.concatenate([bg - (f["kh"] * pr) * (br @ f["Z"]), (bw - f["w"] @ br)[None]])
        sol = _lu_solve_t(f, red)
        dl, du = sol[:n], sol[n]
        dP = tsolve(*f["rp"], (br - band_mv(f["dl"], b_, dl))[:, None])[:, 0]
        return jnp.concatenate([dl, dP, du[None]])

    return factor, solve


def elastic_solver(model, v, tr):
    """Eliminate the total pressure through the gap rows with the kernel inverse, then an (N+1)² LU."""
    n, c = model.n, model.ct.case
    pr = model.p_ref
    ops = elastic_operators(model.grid) if model.ops is None else model.ops
    KT, k0 = ops.Kinv_t, ops.k0
    b_ = model.num.couette.half_bandwidth
    idx = jnp.arange(n)
    zero = jnp.zeros(1)

    def tri(t, z):  # ∂R/∂P @ z, t = (lo, di, up) with the ends zeroed
        lo, di, up = t
        return di * z + lo * jnp.concatenate([zero, z[:-1]]) + up * jnp.concatenate([z[1:], zero])

    def factor(y):
        B = model._blocks(y, v, tr)
        lo, di, up = B["rp"]
        t = (jnp.concatenate([zero, lo[1:]]), di, jnp.concatenate([up[:-1], zero]))
        D, C, kh = B["dg"], B["dpc"], B["kh"]
        # Rᵀ = [[Sᵀ, −D∘K⁻ᵀdx], [(∂R/∂P K⁻¹1)ᵀ, Σ K⁻ᵀdx]], assembled transposed (solved with trans, so LAPACK
        # needs no N² layout copy). One fused pass writes the dense part of all (N+1)²:
        # −D_j (∂R/∂P K⁻¹)ᵀ[j, i] = −D_j (lo_i K⁻ᵀ[j, i−1] + di_i K⁻ᵀ[j, i] + up_i K⁻ᵀ[j, i+1]) (zero in row and
        # column N); then one scatter adds the banded (k/h) p_ref ∂R/∂ln π − (k/h) ∂R/∂P diag(∂p_c) (transposed:
        # entry (i + o, i)) and the last row and column in place.
        ext = lambda a: jnp.concatenate([a, zero])  # noqa: E731
        KTp = jnp.pad(KT, ((0, 1), (1, 2)))
        tl, td, tu = (ext(a)[None, :] for a in t)
        Rt = -ext(D)[:, None] * (tl * KTp[:, :-2] + td * KTp[:, 1:-1] + tu * KTp[:, 2:])
        rows, vals = [], []
        for o, d in zip(range(-b_, b_ + 1), B["dl"]):  # ∂R/∂ln π[i, i+o] = d[i] (zero past the ends)
            rows.append(jnp.clip(idx + o, 0, n - 1))
            vals.append((kh * pr) * d)
        for o, d in zip((-1, 0, 1), t):  # ∂R/∂P[i, i+o] = d[i]
            j = jnp.clip(idx + o, 0, n - 1)
            rows.append(j)
            vals.append(-kh * C[j] * d)
        m1 = ops.Kinv_1  # K⁻¹ 1
        kd = model.grid.ell * ops.Kinv_dx  # K⁻ᵀ dx
        cols = [idx] * len(rows)
        last = jnp.full(n, n)
        rows += [idx, last, jnp.asarray([n])]
        cols += [last, idx, jnp.asarray([n])]
        vals += [-kd * D, tri(t, m1), jnp.sum(kd)[None]]
        Rt = Rt.at[jnp.concatenate(rows), jnp.concatenate(cols)].add(jnp.concatenate(vals))
        return dict(**_lu_factors(Rt), t=t, D=D, C=C, kh=kh, kd=kd)

    def solve(f, rhs):
        bg, br, bw = rhs[:n], rhs[n : 2 * n], rhs[2 * n]
        kh = f["kh"]
        red = jnp.concatenate([(kh * pr) * br - tri(f["t"], bg @ KT), (c.load * kh * bw - f["kd"] @ bg)[None]])
        sol = _lu_solve_t(f, red)
        dl, dU = sol[:n], sol[n]
        cq = (bg - f["D"] * dl + dU) @ KT  # (k/h) q
        dP = (cq / kh - f["C"] * dl) / pr
        return jnp.concatenate([dl, dP, (dU - k0 @ cq)[None]])

    return factor, solve

