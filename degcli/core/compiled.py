"""The compiled engine's kernels (numba): the time loop of ``core.stepping``, one call per leg.

Each kernel steps every design's components over all of a leg's steps with the method of
``core.integrate`` (the 5-stage SDIRK4, gamma = 1/4, Newton's method per stage with the exact derivative,
the stage's slope from its solved equation) and the laws of ``core.viscoelastic``, in the order of the
numpy engine: at each stage, Newton's iteration runs over all components of the batch together until
every one has converged, so both engines take the same iterations and agree to the rounding of exp.

Lanes: the arrays are component-major, (components, designs), and every loop that does a stage's work
runs over the designs innermost, without a branch, so the compiler turns it into vector instructions (4
designs at a time with AVX2). The equal-biaxial flow, the commonest, steps every component of every design
as one flat row of lanes, padded to a multiple of :data:`LANES`: one design's three branches are one vector
(1.2x on one design, 1.6-1.8x on two or three, the same on large batches). The one call that would stop
it, ``exp``, is :func:`vexp`: the same function to an ulp, written in arithmetic the vector units do. The
stretch at every stage time is an input (the driver's, evaluated by the kinematics layer beforehand), so no
material model is compiled here.

Imported only by ``core.stepping`` when the compiled engine runs: numba is not imported otherwise.
Kernels are cached on disk (numba's ``cache=True``): a process pays compilation once per machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from .integrate import A, GAMMA, NEWTON_ITERATIONS, NEWTON_RTOL

_S = len(A)
_A = np.zeros((_S, _S))
for _i, _row in enumerate(A):
    _A[_i, : len(_row)] = _row

_KERNEL = dict(cache=True, nogil=True, error_model="numpy")


@intrinsic
def _bits_as_float(typingctx, bits):
    """The float64 whose IEEE bits are the int64 ``bits`` (a bit cast, which vectorises)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return sig, codegen


#: 1 / k! for k = 13 down to 2: exp(r) on |r| <= ln 2 / 2 to its r^13 term (remainder below 5e-18)
_INV_FACTORIALS = np.array([1.0 / float(np.prod(np.arange(1, k + 1))) for k in range(13, 1, -1)])


@njit(inline="always", **_KERNEL)
def vexp(x):
    """exp(x) to an ulp of numpy's, branch-free: x = k ln 2 + r, exp(r) by its Taylor series, 2^k from its
    bits in two halves (each a normal number, so the largest results and the subnormals come out right).
    nan stays nan, overflow is inf, underflow 0."""
    k = np.floor(x * 1.4426950408889634 + 0.5)
    r = (x - k * 0.6931471803691238) - k * 1.9082149292705877e-10  # ln 2 in two parts: r exact to rounding
    p = _INV_FACTORIALS[0]
    for q in range(1, _INV_FACTORIALS.size):
        p = p * r + _INV_FACTORIALS[q]
    p = (p * r + 1.0) * r + 1.0
    kc = k if k > -1100.0 else -1100.0
    kc = kc if kc < 1100.0 else 1100.0
    half = np.int64(kc) >> 1  # floor(k / 2)
    rest = np.int64(kc) - half
    y = (p * _bits_as_float((half + 1023) << 52)) * _bits_as_float((rest + 1023) << 52)
    y = np.inf if x > 709.782712893384 else y
    return 0.0 if x < -745.1332191019412 else y


@njit(inline="always", **_KERNEL)
def _newton(z, rhs, hg, f, df):
    """One Newton step of a stage equation z - rhs - hg f(z) = 0 with f's derivative df: the new z and whether
    the step was within NEWTON_RTOL (the numpy engine's test)."""
    step = (z - rhs - hg * f) / (1.0 - hg * df)
    zz = z - step
    return zz, abs(step) <= NEWTON_RTOL * (1.0 + abs(zz))


@njit(**_KERNEL)
def _start(s, y, slopes, dt, rhs, z):
    """A stage's right-hand side and Newton start of every component (columns: designs): the step's start
    plus dt times the stages so far, then the previous stage's slope as a predictor."""
    M, n = y.shape
    for c in range(M):
        yc, rc, zc = y[c], rhs[c], z[c]
        if s:
            for j in range(n):
                acc = _A[s, 0] * slopes[0, c, j]
                for q in range(1, s):
                    acc = acc + _A[s, q] * slopes[q, c, j]
                r = yc[j] + dt[j] * acc
                rc[j] = r
                zc[j] = r + (dt[j] * GAMMA) * slopes[s - 1, c, j]
        else:
            for j in range(n):
                rc[j] = yc[j]
                zc[j] = yc[j]


@njit(**_KERNEL)
def _slopes(s, dt, rhs, z, fz, slopes):
    """The stage's slope from its solved equation, (z - rhs) / (dt gamma), where the step has a length."""
    M, n = z.shape
    for c in range(M):
        for j in range(n):
            hg = dt[j] * GAMMA
            slopes[s, c, j] = (z[c, j] - rhs[c, j]) / hg if hg > 0 else fz[c, j]


#: the lanes of the vector units a kernel's components fill (AVX2: 4 doubles); a batch's lanes are padded to a
#: multiple of them, so a small batch (one design's three branches) steps as one vector
LANES = 4


@njit(**_KERNEL)
def _lanes(a, n, P, out):
    """The (N, n) array a (component-major) as P lanes, flat: lane c n + j is a[c, j]; the padding repeats lane 0
    (a copy steps as its original does, so it converges with it: Newton's iterations are those of the batch)."""
    N = a.shape[0]
    for c in range(N):
        for j in range(n):
            out[c * n + j] = a[c, j]
    for q in range(N * n, P):
        out[q] = a[0, 0]


@njit(**_KERNEL)
def _unlanes(lanes, out):
    """The first N n lanes back into the (N, n) array out."""
    N, n = out.shape
    for c in range(N):
        for j in range(n):
            out[c, j] = lanes[c * n + j]


@njit(**_KERNEL)
def flow(log_lam, tau, G, e, dt, sensitivity, E, e_ends, de, SB, VB):
    """The equal-biaxial branches (viscoelastic.branch_flow, q = 4), component-major: log_lam (steps,
    stages, n) the driven ln lambda at the stage times, tau, G and e (N, n), dt (n,). Writes the stage values
    into E (steps, stages, N, n; or (0, ...) to keep none), the step ends into e_ends (steps + 1, N, n),
    with ``sensitivity`` d e_end / d e_start into de (N, n), and at every stage (into SB and VB, (steps,
    stages, n); or (0, ...)) sum G_i (x_i^2 - x_i^-4) (the branches' stress times lambda) and the
    dissipation rate sum G_i (x_i^2 - x_i^-4)^2 / (3 tau_i), as viscoelastic.Branches forms them.

    Every component of every design is a lane of one flat loop (see :data:`LANES`), each with its own step."""
    steps = log_lam.shape[0]
    N, n = e.shape
    P = ((N * n + LANES - 1) // LANES) * LANES
    keep = E.shape[0] > 0
    values = SB.shape[0] > 0
    y, k_tau, rhs, z, fz = np.empty((1, P)), np.empty((1, P)), np.empty((1, P)), np.empty((1, P)), np.zeros((1, P))
    slopes = np.empty((_S, 1, P))
    dslopes = np.empty((_S, P))
    hl, hgl, Ll, dfz = np.zeros(P), np.zeros(P), np.zeros(P), np.zeros(P)
    last_dz, d_end = np.ones(P), np.ones(P)
    yl, zl, rl, fl, kl = y[0], z[0], rhs[0], fz[0], k_tau[0]
    _lanes(e, n, P, yl)
    _lanes(1.0 / (6.0 * tau), n, P, kl)
    for q in range(P):
        hl[q] = dt[q % n if q < N * n else 0]
        hgl[q] = hl[q] * GAMMA
    e_ends[0] = e
    for k in range(steps):
        for s in range(_S):
            _start(s, y, slopes, hl, rhs, z)
            Ls = log_lam[k, s]
            for c in range(N):
                for j in range(n):
                    Ll[c * n + j] = Ls[j]
            for q in range(N * n, P):
                Ll[q] = Ls[0]
            for _ in range(NEWTON_ITERATIONS):
                bad = 0
                for q in range(P):
                    x = vexp(Ll[q] - zl[q])
                    x2 = x * x
                    xq = 1.0 / (x2 * x2)
                    f = (x2 - xq) * kl[q]
                    df = -(2.0 * x2 + 4.0 * xq) * kl[q]
                    zl[q], ok = _newton(zl[q], rl[q], hgl[q], f, df)
                    fl[q] = f
                    dfz[q] = df
                    bad += 0 if ok else 1
                if bad == 0:
                    break
            _slopes(s, hl, rhs, z, fz, slopes)
            if keep:
                _unlanes(zl, E[k, s])
            if values:
                sb, vb = SB[k, s], VB[k, s]
                sb[:] = 0.0
                vb[:] = 0.0
                for c in range(N):
                    for j in range(n):
                        q = c * n + j
                        x = vexp(Ll[q] - zl[q])
                        x2 = x * x
                        d = x2 - 1.0 / (x2 * x2)
                        sb[j] += G[c, j] * d
                        vb[j] += G[c, j] * (d * d) / (3.0 * tau[c, j])
            if sensitivity:
                for q in range(P):
                    drhs = 1.0
                    for r in range(s):
                        drhs = drhs + hl[q] * _A[s, r] * dslopes[r, q]
                    dz = drhs / (1.0 - (hl[q] * GAMMA) * dfz[q])
                    dslopes[s, q] = dfz[q] * dz
                    last_dz[q] = dz
        yl[:] = zl
        _unlanes(yl, e_ends[k + 1])
        if sensitivity:
            for q in range(P):
                d_end[q] = d_end[q] * last_dz[q]
    _unlanes(d_end, de)


@njit(**_KERNEL)
def paired_flow(log1, log2, tau, e, dt, E, e_ends):
    """Branches with two viscous stretches each, flowing isotropically (viscoelastic.PlanarBranches.flow),
    component-major: log1, log2 (steps, stages, n) ln lambda1 and ln lambda2 at the stage times, tau (N, n),
    e (2 N, n) (the first stretches, then the second). Writes E and e_ends as :func:`flow` does."""
    steps = log1.shape[0]
    N, n = tau.shape
    keep = E.shape[0] > 0
    y = e.copy()
    k_tau = 1.0 / (6.0 * tau)
    slopes = np.empty((_S, 2 * N, n))
    rhs = np.empty((2 * N, n))
    z = np.empty((2 * N, n))
    fz = np.zeros((2 * N, n))
    e_ends[0] = y
    for k in range(steps):
        for s in range(_S):
            _start(s, y, slopes, dt, rhs, z)
            L1, L2 = log1[k, s], log2[k, s]
            for _ in range(NEWTON_ITERATIONS):
                bad = 0
                for i in range(N):
                    u, v, ru, rv, kt, fu, fv = z[i], z[N + i], rhs[i], rhs[N + i], k_tau[i], fz[i], fz[N + i]
                    for j in range(n):
                        hg = dt[j] * GAMMA
                        z1 = u[j]
                        z2 = v[j]
                        x1 = vexp(2.0 * (L1[j] - z1))
                        x2 = vexp(2.0 * (L2[j] - z2))
                        x3 = 1.0 / (x1 * x2)
                        f1 = (2.0 * x1 - x2 - x3) * kt[j]
                        f2 = (2.0 * x2 - x1 - x3) * kt[j]
                        J11 = (-4.0 * x1 - 2.0 * x3) * kt[j]
                        J12 = (2.0 * x2 - 2.0 * x3) * kt[j]
                        J21 = (2.0 * x1 - 2.0 * x3) * kt[j]
                        J22 = (-4.0 * x2 - 2.0 * x3) * kt[j]
                        q1 = z1 - ru[j] - hg * f1
                        q2 = z2 - rv[j] - hg * f2
                        a11 = 1.0 - hg * J11
                        a12 = -hg * J12
                        a21 = -hg * J21
                        a22 = 1.0 - hg * J22
                        det = a11 * a22 - a12 * a21
                        st1 = (a22 * q1 - a12 * q2) / det
                        st2 = (a11 * q2 - a21 * q1) / det
                        z1 = z1 - st1
                        z2 = z2 - st2
                        u[j] = z1
                        v[j] = z2
                        fu[j] = f1
                        fv[j] = f2
                        ok = abs(st1) <= NEWTON_RTOL * (1.0 + abs(z1)) and abs(st2) <= NEWTON_RTOL * (1.0 + abs(z2))
                        bad += 0 if ok else 1
                if bad == 0:
                    break
            _slopes(s, dt, rhs, z, fz, slopes)
            if keep:
                E[k, s] = z
        y[:, :] = z
        e_ends[k + 1] = y


@njit(**_KERNEL)
def leak(areal, sigma_0, field_scale, eps, D0, dt, Dst, D_ends):
    """The charge leaking through the film (viscoelastic.Leakage.displacement_rate): areal (steps, stages, n)
    the areal stretch at the stage times, sigma_0, field_scale, eps, D0, dt (n,). Writes the stage values
    into Dst (steps, stages, n; or (0, ...)) and the step ends into D_ends (steps + 1, n)."""
    steps = areal.shape[0]
    n = D0.shape[0]
    keep = Dst.shape[0] > 0
    y = D0.copy().reshape((1, n))
    slopes = np.empty((_S, 1, n))
    rhs = np.empty((1, n))
    z = np.empty((1, n))
    fz = np.zeros((1, n))
    D_ends[0] = D0
    for k in range(steps):
        for s in range(_S):
            _start(s, y, slopes, dt, rhs, z)
            a = areal[k, s]
            zs, rs, fs = z[0], rhs[0], fz[0]
            for _ in range(NEWTON_ITERATIONS):
                bad = 0
                for j in range(n):
                    hg = dt[j] * GAMMA
                    zj = zs[j]
                    E = zj / (eps[j] * a[j])
                    sig = sigma_0[j] * vexp(abs(E) / field_scale[j])
                    f = -sig * zj / eps[j]
                    df = -(sig / eps[j]) * (1.0 + abs(E) / field_scale[j])
                    zs[j], ok = _newton(zj, rs[j], hg, f, df)
                    fs[j] = f
                    bad += 0 if ok else 1
                if bad == 0:
                    break
            _slopes(s, dt, rhs, z, fz, slopes)
            if keep:
                Dst[k, s] = z[0]
        y[:, :] = z
        D_ends[k + 1] = y[0]
