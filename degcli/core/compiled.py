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

from .integrate import A, B, C, GAMMA, NEWTON_ITERATIONS, NEWTON_RTOL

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


def _inverse_factorial(k):
    return 1.0 / float(np.prod(np.arange(1, k + 1)))


#: 1 / k! for k = 4 to 13: the terms of exp(r) on |r| <= ln 2 / 2 beyond r^3 (the remainder below 5e-18)
_B0, _B1, _B2, _B3, _B4, _B5, _B6, _B7, _B8, _B9 = (_inverse_factorial(k) for k in range(4, 14))
_C3, _C2 = _inverse_factorial(3), _inverse_factorial(2)


@njit(inline="always", **_KERNEL)
def vexp(x):
    """exp(x) to an ulp of numpy's, branch-free: x = k ln 2 + r, exp(r) by its Taylor series, 2^k from its
    bits in two halves (each a normal number, so the largest results and the subnormals come out right).
    nan stays nan, overflow is inf, underflow 0. The series' terms beyond r^3 by Estrin's scheme (pairs, then
    pairs of pairs: a short chain of dependent operations, which is what one design's Newton iteration waits
    on), its first four by Horner's (the order that keeps it to an ulp)."""
    k = np.floor(x * 1.4426950408889634 + 0.5)
    r = (x - k * 0.6931471803691238) - k * 1.9082149292705877e-10  # ln 2 in two parts: r exact to rounding
    r2 = r * r
    r4 = r2 * r2
    tail = (((_B0 + _B1 * r) + (_B2 + _B3 * r) * r2) + ((_B4 + _B5 * r) + (_B6 + _B7 * r) * r2) * r4
            + (_B8 + _B9 * r) * (r4 * r4))
    p = (((tail * r + _C3) * r + _C2) * r + 1.0) * r + 1.0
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


@njit(inline="always", **_KERNEL)  # (inlined: a call per stage cost the kernels about 8 %)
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


@njit(inline="always", **_KERNEL)  # (inlined: a call per stage cost the kernels about 8 %)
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


@njit(inline="always", **_KERNEL)
def _lanes(a, n, P, out):
    """The (N, n) array a (component-major) as P lanes, flat: lane c n + j is a[c, j]; the padding repeats lane 0
    (a copy steps as its original does, so it converges with it: Newton's iterations are those of the batch)."""
    N = a.shape[0]
    for c in range(N):
        for j in range(n):
            out[c * n + j] = a[c, j]
    for q in range(N * n, P):
        out[q] = a[0, 0]


@njit(inline="always", **_KERNEL)
def _unlanes(lanes, out):
    """The first N n lanes back into the (N, n) array out."""
    N, n = out.shape
    for c in range(N):
        for j in range(n):
            out[c, j] = lanes[c * n + j]


@njit(**_KERNEL)
def flow(log_lam, tau, G, e, dt, sensitivity, E, e_ends, de, SB, VB):
    """:func:`flow_and_leak` without leakage: the branches alone."""
    none = np.empty((0,) + log_lam.shape[1:])
    ones = np.ones(e.shape[1])
    flow_and_leak(log_lam, tau, G, e, dt, sensitivity, E, e_ends, de, SB, VB, none, ones, ones, ones, ones, none,
                  np.empty((0, e.shape[1])))


@njit(**_KERNEL)
def flow_and_leak(log_lam, tau, G, e, dt, sensitivity, E, e_ends, de, SB, VB, areal, sigma_0, field_scale, eps, D0,
                  Dst, D_ends):
    """The equal-biaxial branches (viscoelastic.branch_flow, q = 4), component-major: log_lam (steps,
    stages, n) the driven ln lambda at the stage times, tau, G and e (N, n), dt (n,). Writes the stage values
    into E (steps, stages, N, n; or (0, ...) to keep none), the step ends into e_ends (steps + 1, N, n),
    with ``sensitivity`` d e_end / d e_start into de (N, n), and at every stage (into SB and VB, (steps,
    stages, n); or (0, ...)) sum G_i (x_i^2 - x_i^-4) (the branches' stress times lambda) and the
    dissipation rate sum G_i (x_i^2 - x_i^-4)^2 / (3 tau_i), as viscoelastic.Branches forms them.

    Every component of every design is a lane of one flat loop (see :data:`LANES`), each with its own step.

    Where areal has the steps (leakage: the areal stretch at the stage times), the charge is stepped with the
    branches as :func:`leak` steps it (sigma_0, field_scale, eps, D0 (n,); into Dst and D_ends as there): each
    system's Newton iteration as its own (the same iterations as apart), the two in one loop, so the processor
    overlaps their chains of dependent operations (each waits on its exp and divisions)."""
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
    Gl, tau3, g_d, v_d = np.empty(P), np.empty(P), np.empty(P), np.empty(P)  # (the values' lanes)
    _lanes(G, n, P, Gl)
    _lanes(3.0 * tau, n, P, tau3)
    leaking = areal.shape[0] > 0
    keep_D = Dst.shape[0] > 0
    yD, rD, zD, fD = D0.copy().reshape((1, n)), np.empty((1, n)), np.empty((1, n)), np.zeros((1, n))
    slopes_D = np.empty((_S, 1, n))
    if leaking:
        D_ends[0] = D0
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
            if leaking:
                _start(s, yD, slopes_D, dt, rD, zD)
            branches_open, charge_open = True, leaking
            for _ in range(NEWTON_ITERATIONS):
                if charge_open:
                    charge_open = _leak_iteration(zD[0], rD[0], fD[0], areal[k, s], dt, sigma_0, field_scale, eps) > 0
                if not branches_open:
                    if not charge_open:
                        break
                    continue
                bad = 0
                for q in range(P):
                    x = vexp(Ll[q] - zl[q])
                    x2 = x * x
                    xq = 1.0 / (x2 * x2)
                    f = (x2 - xq) * kl[q]
                    df = -(2.0 * x2 + 4.0 * xq) * kl[q]
                    zz, ok = _newton(zl[q], rl[q], hgl[q], f, df)
                    zl[q] = zz
                    fl[q] = f
                    dfz[q] = df
                    bad += 0 if ok else 1
                branches_open = bad > 0
                if not (branches_open or charge_open):
                    break
            _slopes(s, hl, rhs, z, fz, slopes)
            if leaking:
                _slopes(s, dt, rD, zD, fD, slopes_D)
                if keep_D:
                    Dst[k, s] = zD[0]
            if keep:
                _unlanes(zl, E[k, s])
            if values:  # at where the iteration ended, every lane at once; the sums over the components after
                for q in range(P):
                    x = vexp(Ll[q] - zl[q])
                    x2 = x * x
                    d = x2 - 1.0 / (x2 * x2)
                    g_d[q] = Gl[q] * d
                    v_d[q] = Gl[q] * (d * d) / tau3[q]
                sb, vb = SB[k, s], VB[k, s]
                sb[:] = 0.0
                vb[:] = 0.0
                for c in range(N):
                    for j in range(n):
                        sb[j] += g_d[c * n + j]
                        vb[j] += v_d[c * n + j]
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
        if leaking:
            yD[:, :] = zD
            D_ends[k + 1] = yD[0]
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


@njit(inline="always", **_KERNEL)
def _leak_iteration(zs, rs, fs, a, dt, sigma_0, field_scale, eps):
    """One Newton iteration of the leaking charge's stage equations (viscoelastic.Leakage.displacement_rate) at the
    areal stretch a, every design's: z, its right-hand side and its slope zs, rs, fs (n,). Returns how many have not
    converged."""
    bad = 0
    for j in range(zs.shape[0]):
        hg = dt[j] * GAMMA
        zj = zs[j]
        E = zj / (eps[j] * a[j])
        sig = sigma_0[j] * vexp(abs(E) / field_scale[j])
        f = -sig * zj / eps[j]
        df = -(sig / eps[j]) * (1.0 + abs(E) / field_scale[j])
        zs[j], ok = _newton(zj, rs[j], hg, f, df)
        fs[j] = f
        bad += 0 if ok else 1
    return bad


@njit(inline="always", **_KERNEL)
def _leakage_loss(field, sigma_0, field_scale):
    """The leakage's dissipation rate sigma(E) E^2 at the true field E [W/m^3] (viscoelastic.Leakage.dissipation_rate)."""
    return sigma_0 * vexp(abs(field) / field_scale) * (field * field)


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
                if _leak_iteration(zs, rs, fs, a, dt, sigma_0, field_scale, eps) == 0:
                    break
            _slopes(s, dt, rhs, z, fz, slopes)
            if keep:
                Dst[k, s] = z[0]
        y[:, :] = z
        D_ends[k + 1] = y[0]


@njit(**_KERNEL)
def _end_stresses(end_log, end_lam, e_ends, G, tau, s_end):
    """The equal-biaxial branches' stress at the steps' ends (:func:`_branch_state`'s) into s_end (steps + 1, n):
    end_log and end_lam ln lambda and lambda there, e_ends (steps + 1, K, n) the viscous stretches."""
    for k in range(end_log.shape[0]):
        for j in range(end_log.shape[1]):
            s_end[k, j] = _branch_state(False, j, G, tau, end_log[k, j], 0.0, end_lam[k, j], e_ends[k, :, j])[0]


@njit(**_KERNEL)
def _branches_and_charge(log1, log2, paired, tau, G, e0, dt, SB, VB, areal, sigma_0, field_scale, eps, D0, Dst, e_ends,
                         D_ends):
    """A leg's branches stepped from e0 (K, n) (:func:`flow_and_leak` with its values SB, VB, or (0, ...) for none;
    :func:`paired_flow` for ``paired``, log2 its ln lambda2) and its charge from D0 (leaking as :func:`leak` steps
    it where areal, the areal stretch at the stage times, has the steps: with the branches where it can; else held):
    into e_ends (steps + 1, K, n), Dst (steps, stages, n; or (0, ...)) and D_ends (steps + 1, n)."""
    K = e0.shape[0]
    leaking = areal.shape[0] > 0
    together = K > 0 and not paired
    if together:
        flow_and_leak(log1, tau, G, e0, dt, False, np.empty((0, _S, K, e0.shape[1])), e_ends, np.ones(e0.shape), SB,
                      VB, areal, sigma_0, field_scale, eps, D0, Dst, D_ends)
    elif K:
        paired_flow(log1, log2, tau, e0, dt, np.empty((0, _S, K, e0.shape[1])), e_ends)
    else:
        SB[:] = 0.0
        VB[:] = 0.0
        for k in range(e_ends.shape[0]):
            e_ends[k] = e0
    if leaking and not together:
        leak(areal, sigma_0, field_scale, eps, D0, dt, Dst, D_ends)
    elif not leaking:
        for k in range(D_ends.shape[0]):
            D_ends[k] = D0


@njit(**_KERNEL)
def march(log_lam, end_log, end_lam, tau, G, e0, dt, e_ends, SB, VB, s_end):
    """Equal-biaxial branches stepped over a leg with their values at the stages (:func:`flow`'s SB and VB, (steps,
    stages, n)), and their stress at the steps' ends into s_end (steps + 1, n): end_log and end_lam ln lambda and
    lambda there. Into e_ends (steps + 1, K, n) the viscous stretches there."""
    none, ones = np.empty((0,) + log_lam.shape[1:]), np.ones(e0.shape[1])
    _branches_and_charge(log_lam, none, False, tau, G, e0, dt, SB, VB, none, ones, ones, ones, ones, none, e_ends,
                         np.empty((e_ends.shape[0], e0.shape[1])))
    _end_stresses(end_log, end_lam, e_ends, G, tau, s_end)


@njit(**_KERNEL)
def stage_integrals(lam, lam_dot, stress_eq, SB, VB, D, held_D, dt, leaking, sigma_0, field_scale, eps, q):
    """Each step's integrals per volume into q (4, steps, n), by the method's weights (rate._power's, equal-biaxial,
    and rate._per_step): the mechanical work 2 s lam_dot, s the film's stress at no charge stress_eq, the branches'
    SB / lam and the charge's - D^2 / (eps lam^5); the viscous dissipation VB; the leakage's where ``leaking``; the
    circuit's flow term 2 D^2 lam_dot / (eps lam^5). lam, lam_dot, stress_eq, SB, VB (steps, stages, n) at the
    stage times; D the charge there, or (0, stages, n) for held_D (n,) throughout."""
    steps, n = lam.shape[0], lam.shape[2]
    given = D.shape[0] > 0
    for j in range(n):
        for k in range(steps):
            a0, a1, a2, a3 = 0.0, 0.0, 0.0, 0.0
            for i in range(_S):
                d = D[k, i, j] if given else held_D[j]
                lm = lam[k, i, j]
                l2 = lm * lm
                charge = d * d / (eps[j] * (l2 * l2 * lm))
                s = stress_eq[k, i, j] + SB[k, i, j] / lm - charge
                loss = 0.0
                if leaking:
                    loss = _leakage_loss(d / (eps[j] * l2), sigma_0[j], field_scale[j])
                w = _B[i]
                a0 += w * (2.0 * s * lam_dot[k, i, j])
                a1 += w * VB[k, i, j]
                a2 += w * loss
                a3 += w * (2.0 * charge * lam_dot[k, i, j])
            q[0, k, j] = dt[j] * a0
            q[1, k, j] = dt[j] * a1
            q[2, k, j] = dt[j] * a2
            q[3, k, j] = dt[j] * a3


@njit(**_KERNEL)
def held(log_lam, lam, lam_dot, stress_eq, areal, dt, e0, D0, tau, G, sigma_0, field_scale, eps, end_log, end_lam,
         e_ends, D_ends, s_end, q):
    """rate.run_held of equal-biaxial branches in one call: the leg stepped (:func:`flow` with its values, the
    charge by :func:`leak` where areal (the areal stretch at the stage times) has the steps, else held), and its
    integrals per volume into q (3, n): :func:`stage_integrals`' first three over the leg. log_lam, lam, lam_dot,
    stress_eq (steps, stages, n) at the stage times; end_log and end_lam ln lambda and lambda at the steps' ends
    (steps + 1, n). Into e_ends (steps + 1, K, n) and D_ends (steps + 1, n) the states there, into s_end the
    branches' stress there."""
    steps, n = log_lam.shape[0], e0.shape[1]
    leaking = areal.shape[0] > 0
    SB, VB = np.zeros((steps, _S, n)), np.zeros((steps, _S, n))
    Dst = np.empty((steps if leaking else 0, _S, n))
    _branches_and_charge(log_lam, np.empty((0, _S, n)), False, tau, G, e0, dt, SB, VB, areal, sigma_0, field_scale,
                         eps, D0, Dst, e_ends, D_ends)
    per_step = np.empty((4, steps, n))
    stage_integrals(lam, lam_dot, stress_eq, SB, VB, Dst, D0, dt, leaking, sigma_0, field_scale, eps, per_step)
    for j in range(n):
        for c in range(3):
            total = 0.0
            for k in range(steps):
                total += per_step[c, k, j]
            q[c, j] = total
    _end_stresses(end_log, end_lam, e_ends, G, tau, s_end)


# --- root searches inside a step ------------------------------------------------------------------------
# A root the numpy engine finds by stepping part of a step again and again (an open circuit meeting a limit, the
# edge turning a corner), found here in one call per batch: the stretch and the limit curves come in as Chebyshev
# series in a fraction u of their span, the whole ramp's (``core.rate.ramp_series``) or the step's own
# (``core.rate.step_series``: the material evaluated by its own models beforehand, at the series' nodes), the
# branches and the leaking charge are stepped by the kernels above, and Chandrupatla's method runs as
# ``core.roots.find_root`` runs it, one problem at a time. A piece of a step is the part of the series from u0 over
# span (fractions of their span, dt long).

#: what a root search finds: where an open circuit's least slack min_k D_k^2 / D^2 - 1 is zero (its
#: curves the open circuit's events), or where the edge leaves its mode (``rate._Edge._leave``)
SLACK, LEAVE = 0, 1

_C = np.array(C)
_B = np.array(B)
_EPS = np.finfo(np.float64).eps


@njit(inline="always", **_KERNEL)
def _series(coef, u):
    """The Chebyshev series coef (terms,) at u in [0, 1] (Clenshaw's recurrence, in 2 u - 1)."""
    x = 2.0 * u - 1.0
    b1 = 0.0
    b2 = 0.0
    for q in range(coef.shape[0] - 1, 0, -1):
        b1, b2 = 2.0 * x * b1 - b2 + coef[q], b1
    return x * b1 - b2 + coef[0]


@njit(**_KERNEL)
def series_coefficients(to_coefficients, values, coef):
    """The Chebyshev coefficients of series given at their nodes: coef[q, k, j] = sum_m to_coefficients[k, m]
    values[q, m, j] (rate.step_series), each summed in m's order, so a design's coefficients are the same in any
    batch (numpy's einsum took about 20 times as long on one design's; a BLAS product's order depends on the
    batch's width)."""
    Q, M, n = values.shape
    K = to_coefficients.shape[0]
    acc = np.empty(K)
    for q in range(Q):
        for j in range(n):
            acc[:] = 0.0
            for m in range(M):
                x = values[q, m, j]
                for k in range(K):
                    acc[k] += to_coefficients[k, m] * x
            for k in range(K):
                coef[q, k, j] = acc[k]


#: a limit curve's form along a step (rate.StepSeries.form): it does not count (inf), it reads the branches'
#: stress along 1, along 2
ABSENT, READS_1, READS_2 = 1, 2, 4


@njit(inline="always", **_KERNEL)
def _curve(form, c0, c1, c2, u, s1, s2):
    """A limit curve's D^2 at u with the branches' stresses s1 and s2: c0 + c1 s1 + c2 s2, the terms it reads alone
    (an infinite stress leaves the curves that do not read it as they are)."""
    if form & ABSENT:
        return np.inf
    d2 = _series(c0, u)
    if form & READS_1:
        d2 = d2 + _series(c1, u) * s1
    if form & READS_2:
        d2 = d2 + _series(c2, u) * s2
    return d2


@njit(**_KERNEL)
def _step_piece(j, x, u0, span, dt, e0, paired, tau, G, log1_c, log2_c, E):
    """Problem j's piece of its step from u0 over x span (of series dt long) stepped from the viscous stretches e0:
    (ln lambda1 at its stages, ln lambda2 there, both (1, stages, 1); its ends (2, K, 1); its length), its stage
    values into E ((1, stages, K, 1), or (0, ...) to keep none)."""
    K = e0.shape[0]
    h = np.full(1, x * span[j] * dt[j])
    L1 = np.empty((1, _S, 1))
    L2 = np.empty((1, _S, 1))
    for i in range(_S):
        u = u0[j] + _C[i] * (x * span[j])
        L1[0, i, 0] = _series(log1_c[:, j], u)
        L2[0, i, 0] = _series(log2_c[:, j], u) if paired else 0.0
    e = np.empty((K, 1))
    for c in range(K):
        e[c, 0] = e0[c, j]
    ends = np.empty((2, K, 1))
    if K == 0:
        ends[1] = e
    elif paired:
        paired_flow(L1, L2, tau[:, j:j + 1].copy(), e, h, E, ends)
    else:
        flow(L1, tau[:, j:j + 1].copy(), G[:, j:j + 1].copy(), e, h, False, E, ends, np.ones((K, 1)),
             np.empty((0, _S, 1)), np.empty((0, _S, 1)))
    return L1, L2, ends, h


@njit(**_KERNEL)
def _branch_state(paired, j, G, tau, l1, l2, lam, ez):
    """The branches' stresses along 1 and 2 [Pa] and their dissipation rate [W/m^3] for problem j at ln lambda1 l1,
    ln lambda2 l2 (paired branches) and stretch lam, the viscous stretches ez (K,), as viscoelastic.Branches and
    PlanarBranches form them."""
    s1 = 0.0
    s2 = 0.0
    visc = 0.0
    if paired:
        N = ez.shape[0] // 2
        for b in range(N):
            x1 = vexp(2.0 * (l1 - ez[b]))
            x2 = vexp(2.0 * (l2 - ez[N + b]))
            x3 = 1.0 / (x1 * x2)
            s1 += G[b, j] * (x1 - x3)
            s2 += G[b, j] * (x2 - x3)
            mean = (x1 + x2 + x3) / 3.0
            visc += G[b, j] / (2.0 * tau[b, j]) * ((x1 - mean) ** 2 + (x2 - mean) ** 2 + (x3 - mean) ** 2)
        return s1 / lam, s2 / vexp(l2), visc
    for b in range(ez.shape[0]):
        xx = vexp(l1 - ez[b])
        x2 = xx * xx
        d = x2 - 1.0 / (x2 * x2)
        s1 += G[b, j] * d
        visc += G[b, j] * (d * d) / (3.0 * tau[b, j])
    s1 = s1 / lam
    return s1, s1, visc


@njit(**_KERNEL)
def _piece(kind, j, x, u0, span, dt, e0, paired, tau, G, leaking, sigma_0, field_scale, eps, D0, cap, mode, lam_c,
           log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie):
    """The value whose root is sought, for problem j at x: the piece of its step from u0 over x span (of series
    dt long) stepped from the viscous stretches e0 (and, for a SLACK with ``leaking``, the charge D0), then the limit
    curves at its end with the branches' stress there, into v (the cap, then the curves). Returns (value, the lowest
    curve's row)."""
    K = e0.shape[0]
    L1, L2, ends, h = _step_piece(j, x, u0, span, dt, e0, paired, tau, G, log1_c, log2_c, np.empty((0, _S, K, 1)))
    v[0] = cap[j]
    k = _curves_at(j, u0[j] + x * span[j], paired, G, tau, lam_c, log1_c, log2_c, c0, c1, c2, form, ends[1, :, 0], v)
    low = v[1 + k]
    if kind == SLACK:
        D = D0[j]
        if leaking[j]:
            areal = np.empty((1, _S, 1))
            for i in range(_S):
                areal[0, i, 0] = _series(areal_c[:, j], u0[j] + _C[i] * (x * span[j]))
            D_ends = np.empty((2, 1))
            leak(areal, sigma_0[j:j + 1], field_scale[j:j + 1], eps[j:j + 1], D0[j:j + 1], h, np.empty((0, _S, 1)),
                 D_ends)
            D = D_ends[1, 0]
        return _slack(low, D), k
    return _leave(v, mode[j], tie), k


@njit(**_KERNEL)
def _curves_at(j, u, paired, G, tau, lam_c, log1_c, log2_c, c0, c1, c2, form, ez, v):
    """Problem j's limit curves at u with the branches' stress at the viscous stretches ez (K,) into v[1:] (v[0] is
    the caller's); the lowest curve's row (np.argmin's and np.min's: a nan first)."""
    l2 = _series(log2_c[:, j], u) if paired else 0.0
    s1, s2, _ = _branch_state(paired, j, G, tau, _series(log1_c[:, j], u), l2, _series(lam_c[:, j], u), ez)
    for r in range(c0.shape[0]):
        v[r + 1] = _curve(form[r, j], c0[r, :, j], c1[r, :, j], c2[r, :, j], u, s1, s2)
    return _first_lowest(v[1:])


@njit(inline="always", **_KERNEL)
def _slack(low, D):
    """An open circuit's least slack: the lowest curve's D^2 over the charge's, less one (inf without charge)."""
    return low / (D * D) - 1.0 if D > 0 else np.inf


@njit(inline="always", **_KERNEL)
def _lower(a, b):
    """np.minimum's: the lower of a and b, nan if either is."""
    return a if (a != a or a < b) else b


@njit(**_KERNEL)
def _leave(v, mode, tie):
    """How far the edge is from leaving ``mode`` at the levels v (the cap, then the curves), as rate._Edge._leave
    (its tie allowance tie, rate.TIE_RTOL; its nan wherever a level is)."""
    R = v.shape[0] - 1
    on_k = mode if mode < R else R
    lowest = v[0]
    for r in range(1, R + 1):
        lowest = _lower(lowest, v[r])
    if mode == R + 1:
        return -lowest
    on = v[on_k]
    other = np.inf
    for r in range(R + 1):
        if r == on_k:
            continue
        if r == 0:
            level = v[0] * (1.0 + tie) + 1e-300
        else:
            level = v[r] if np.isinf(v[r]) else v[r] + tie * abs(v[r]) + 1e-300
        other = _lower(other, level)
    return _lower(other - on, on)


@njit(**_KERNEL)
def _root(kind, j, f_a, f_b, xtol, u0, span, dt, e0, paired, tau, G, leaking, sigma_0, field_scale, eps, D0, cap, mode,
          lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie):
    """The root in [0, 1] of :func:`_piece`'s value for problem j, bracketed by its values f_a and f_b at 0 and 1,
    by Chandrupatla's method as ``core.roots.find_root`` takes it (its steps, its tolerance xtol, its end where an
    end is a zero; for the edge's LEAVE, ``past``: the end of the last bracket past the crossing)."""
    a, b = 0.0, 1.0
    root = a if abs(f_a) <= abs(f_b) else b
    if f_a == 0 or f_b == 0:
        return root
    c, f_c, t = b, f_b, 0.5
    for _ in range(100):
        xt = a + t * (b - a)
        f_t = _piece(kind, j, xt, u0, span, dt, e0, paired, tau, G, leaking, sigma_0, field_scale, eps, D0, cap, mode,
                     lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie)[0]
        if np.sign(f_t) == np.sign(f_a):
            c, f_c = a, f_a
        else:
            c, f_c = b, f_b
            b, f_b = a, f_a
        a, f_a = xt, f_t
        xm, fm = (a, f_a) if abs(f_a) < abs(f_b) else (b, f_b)
        root = (a if f_a <= 0 else b) if kind == LEAVE else xm
        tol = 2.0 * _EPS * abs(xm) + xtol
        tlim = tol / abs(b - c)
        if tlim > 0.5 or fm == 0 or not np.isfinite(tlim):
            break
        xi = (a - b) / (c - b)
        ph = (f_a - f_b) / (f_c - f_b)
        if ph * ph < xi and (1.0 - ph) ** 2 < 1.0 - xi:
            t = f_a / (f_b - f_a) * f_c / (f_b - f_c) + (c - a) / (b - a) * f_a / (f_c - f_a) * f_b / (f_c - f_b)
        else:
            t = 0.5
        t = min(max(t, tlim), 1.0 - tlim)
        if not np.isfinite(t):
            t = 0.5
    return root


@njit(**_KERNEL)
def step_roots(dt, fa, fb, xtol, e0, paired, tau, G, leaking, sigma_0, field_scale, eps, D0, lam_c, log1_c, log2_c,
               areal_c, c0, c1, c2, form, roots, rows):
    """:func:`_root` of an open circuit's least slack over the whole step of every problem j (columns), into roots,
    and the lowest curve's row there into rows."""
    m = dt.shape[0]
    u0, span, cap, mode = np.zeros(m), np.ones(m), np.zeros(m), np.zeros(m, np.int64)
    v = np.empty(c0.shape[0] + 1)
    for j in range(m):
        root = _root(SLACK, j, fa[j], fb[j], xtol, u0, span, dt, e0, paired, tau, G, leaking, sigma_0, field_scale,
                     eps, D0, cap, mode, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, 0.0)
        roots[j] = root
        rows[j] = _piece(SLACK, j, root, u0, span, dt, e0, paired, tau, G, leaking, sigma_0, field_scale, eps, D0, cap,
                         mode, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, 0.0)[1]


@njit(**_KERNEL)
def _pack(lam_c, log1_c, log2_c, c0, c1, c2):
    """Every series a slack reads, per problem: (m, terms, quantities), the quantities the stretch, ln lambda1, ln
    lambda2, then each curve's c0, its c1, its c2 (rows R each), so that :func:`_at_packed` runs their recurrences
    side by side."""
    T, m = lam_c.shape
    R = c0.shape[0]
    out = np.empty((m, T, 3 + 3 * R))
    for j in range(m):
        for t in range(T):
            out[j, t, 0] = lam_c[t, j]
            out[j, t, 1] = log1_c[t, j]
            out[j, t, 2] = log2_c[t, j]
            for r in range(R):
                out[j, t, 3 + r] = c0[r, t, j]
                out[j, t, 3 + R + r] = c1[r, t, j]
                out[j, t, 3 + 2 * R + r] = c2[r, t, j]
    return out


@njit(**_KERNEL)
def _at_packed(pack, u, out, b1, b2):
    """Every series of one problem's :func:`_pack` at u into out: :func:`_series`'s recurrence, each quantity's the
    same operations, all of them side by side (one chain of dependent steps for them all, not one each)."""
    T, Q = pack.shape
    x = 2.0 * u - 1.0
    for q in range(Q):
        b1[q] = 0.0
        b2[q] = 0.0
    for t in range(T - 1, 0, -1):
        for q in range(Q):
            b = 2.0 * x * b1[q] - b2[q] + pack[t, q]
            b2[q] = b1[q]
            b1[q] = b
    for q in range(Q):
        out[q] = x * b1[q] - b2[q] + pack[0, q]


@njit(**_KERNEL)
def _slack_packed(j, u, pack, paired, G, tau, form, ez, D, v, at, b1, b2):
    """An open circuit's least slack for problem j at u (its series packed, :func:`_pack`), the viscous stretches ez
    and the charge D there, as :func:`_piece` forms it; the curves into v[1:]. Returns (slack, the lowest row)."""
    _at_packed(pack, u, at, b1, b2)
    R = form.shape[0]
    s1, s2, _ = _branch_state(paired, j, G, tau, at[1], at[2] if paired else 0.0, at[0], ez)
    for r in range(R):
        f = form[r, j]
        if f & ABSENT:
            v[r + 1] = np.inf
            continue
        d2 = at[3 + r]
        if f & READS_1:
            d2 = d2 + at[3 + R + r] * s1
        if f & READS_2:
            d2 = d2 + at[3 + 2 * R + r] * s2
        v[r + 1] = d2
    k = _first_lowest(v[1:])
    return _slack(v[1 + k], D), k


@njit(**_KERNEL)
def open_circuit_end(log1, log2, areal, dt, duration, tol, e0, D0, paired, tau, G, leaking, sigma_0, field_scale, eps,
                     lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, first, theta, event, started):
    """rate.find_open_circuit_end of every problem j (columns) in one call: the open circuit marched over the steps of
    dt from the viscous stretches e0 (K, m) and the charge D0 (leaking where ``leaking``; log1, log2 and areal the
    driven ln lambda1, ln lambda2 (paired branches; else (0, stages, m)) and the areal stretch (leaking; else the
    same) at the stage times, (steps, stages, m)), its least slack at every step's end read from Chebyshev series
    over the whole ramp (duration[j] long: rate.StepSeries, u in [0, 1] its fraction), and where it first falls
    below zero the root inside that step (its fraction, to 1e-12). Into first the step that brackets it (-1: none),
    theta the fraction, event the lowest curve's row there (at the start where the slack is below -tol:
    ``started``)."""
    K, m = e0.shape
    steps = log1.shape[0]
    R = c0.shape[0]
    ends, D_ends = np.empty((steps + 1, K, m)), np.empty((steps + 1, m))
    none_S = np.empty((0, _S, m))
    _branches_and_charge(log1, log2, paired, tau, G, e0, dt, none_S, none_S, areal, sigma_0, field_scale, eps, D0,
                         none_S, ends, D_ends)
    pack = _pack(lam_c, log1_c, log2_c, c0, c1, c2)
    Q = pack.shape[2]
    at, b1, b2, v = np.empty(Q), np.empty(Q), np.empty(Q), np.empty(R + 1)
    u0, span, e_at, D_at = np.zeros(m), np.full(m, 1.0 / steps), np.empty((K, m)), np.empty(m)
    cap, mode = np.zeros(m), np.zeros(m, np.int64)
    for j in range(m):
        g_a, k0 = _slack_packed(j, 0.0, pack[j], paired, G, tau, form, ends[0, :, j], D_ends[0, j], v, at, b1, b2)
        started[j] = g_a < -tol
        first[j], theta[j], event[j] = -1, np.nan, k0 if started[j] else -1
        if started[j]:
            continue
        g_b = g_a
        for k in range(1, steps + 1):
            g_b = _slack_packed(j, k / steps, pack[j], paired, G, tau, form, ends[k, :, j], D_ends[k, j], v, at, b1,
                                b2)[0]
            if g_b < 0.0:  # the step that brackets the first crossing
                first[j] = k - 1
                break
            g_a = g_b
        if first[j] < 0:
            continue
        u0[j] = first[j] / steps
        for c in range(K):
            e_at[c, j] = ends[first[j], c, j]
        D_at[j] = D_ends[first[j], j]
        root = _root(SLACK, j, g_a, g_b, 1e-12, u0, span, duration, e_at, paired, tau, G, leaking, sigma_0,
                     field_scale, eps, D_at, cap, mode, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, 0.0)
        theta[j] = root
        event[j] = _piece(SLACK, j, root, u0, span, duration, e_at, paired, tau, G, leaking, sigma_0, field_scale, eps,
                          D_at, cap, mode, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, 0.0)[1]


# --- the periodic steady state ----------------------------------------------------------------------------


@njit(**_KERNEL)
def _cycle_map(logs, tau, G, dts, e, P, dP, ends, none_E, none_S):
    """The equal-biaxial branches' one-cycle map from e (components, n): each ramp's leg (logs[r] its ln lambda at
    the stage times, dts[r] its step) in turn, as rate.cycle_map steps them; into P and its derivative dP."""
    K, n = e.shape
    y = e.copy()
    dP[:, :] = 1.0
    d = np.ones((K, n))
    for r in range(logs.shape[0]):
        flow(logs[r], tau, G, y, dts[r], True, none_E, ends[r], d, none_S, none_S)
        y = ends[r, -1].copy()
        for c in range(K):
            for j in range(n):
                dP[c, j] = dP[c, j] * d[c, j]
    P[:, :] = y


@njit(**_KERNEL)
def _changes(P, x, tol, change):
    """Each design's largest |P - x| over its components (nan where any is: np.max's), into change; whether every
    one is below tol."""
    K, n = P.shape
    settled = True
    for j in range(n):
        worst = 0.0
        for c in range(K):
            a = abs(P[c, j] - x[c, j])
            if worst == worst and (a > worst or a != a):  # (nan, once met, stays)
                worst = a
        change[j] = worst
        settled = settled and worst < tol
    return settled


@njit(**_KERNEL)
def steady_state(logs, tau, G, dts, e0, tol, newton_iterations, repetitions, e, found, change, contraction):
    """rate.periodic_steady_state of equal-biaxial branches, its every step: Newton's method on P(e) = e with P's
    exact derivative from e0 (a wild step held to 1 in ln xi; a step that is not finite replaced by P), then plain
    repetition, until every design's largest change over a cycle is below tol. Component-major arrays (K, n);
    writes the steady state into e, whether found, the last change and the contraction dP; returns (the
    iterations, 1 where repetition was needed). logs (ramps, steps, stages, n), dts (ramps, n): every ramp of
    the cycle takes the same number of steps."""
    K, n = e0.shape
    ends = np.empty((logs.shape[0], logs.shape[1] + 1, K, n))
    none_E, none_S = np.empty((0, _S, K, n)), np.empty((0, _S, n))
    x = e0.copy()
    P, dP = np.empty((K, n)), np.empty((K, n))
    it = 0
    for it in range(1, newton_iterations + 1):
        _cycle_map(logs, tau, G, dts, x, P, dP, ends, none_E, none_S)
        settled = _changes(P, x, tol, change)
        if settled:
            e[:, :] = P
            found[:] = True
            contraction[:, :] = dP
            return it, 0
        for c in range(K):
            for j in range(n):
                step = (P[c, j] - x[c, j]) / (dP[c, j] - 1.0)
                x[c, j] = P[c, j] if not np.isfinite(step) else x[c, j] - min(max(step, -1.0), 1.0)
    for r in range(repetitions):
        _cycle_map(logs, tau, G, dts, x, P, dP, ends, none_E, none_S)
        settled = _changes(P, x, tol, change)
        x[:, :] = P
        if settled:
            e[:, :] = x
            found[:] = True
            contraction[:, :] = dP
            return it + r + 1, 1
    e[:, :] = x
    for j in range(n):
        found[j] = change[j] < tol
    contraction[:, :] = dP
    return it + repetitions, 1


# --- a step of the edge with corners inside ---------------------------------------------------------------


@njit(inline="always", **_KERNEL)
def _first_lowest(v):
    """np.argmin's index of v: the first nan, else the first of the lowest."""
    k = 0
    for r in range(v.shape[0]):
        if v[r] != v[r]:
            return r
        if v[r] < v[k]:
            k = r
    return k


@njit(**_KERNEL)
def _piece_quadratures(j, x, u0, span, dt, e0, paired, tau, G, leaking, sigma_0, field_scale, eps, cap, lam_c,
                       log1_c, log2_c, areal_c, c0, c1, c2, form, lamdot_c, work_c, charge_c, dl2_c, e_end, q):
    """The piece of problem j's step from u0 over x span stepped on the edge under the charge cap, as
    rate._Edge.step takes it: the viscous stretches at its end into e_end (K,), and into q the integrals over it
    per volume (rate._power's: the mechanical work, the viscous and the leakage dissipation, the circuit's flow
    term), by the method's weights. Along the step: the stretch rate lamdot_c, the film's work stress W' at no
    charge work_c, D^2's factor in it (and in the flow term) charge_c = a' / (eps a^3), and lambda2' dl2_c."""
    K = e0.shape[0]
    E = np.empty((1, _S, K, 1))
    L1, L2, ends, h = _step_piece(j, x, u0, span, dt, e0, paired, tau, G, log1_c, log2_c, E)
    for c in range(K):
        e_end[c] = ends[1, c, 0]
    R = c0.shape[0]
    acc = np.zeros(4)
    for i in range(_S):
        u = u0[j] + _C[i] * (x * span[j])
        s1, s2, visc = _branch_state(paired, j, G, tau, L1[0, i, 0], L2[0, i, 0], _series(lam_c[:, j], u),
                                     E[0, i, :, 0])
        low = cap[j]
        for r in range(R):
            low = _lower(low, _curve(form[r, j], c0[r, :, j], c1[r, :, j], c2[r, :, j], u, s1, s2))
        D = np.sqrt(max(low, 0.0)) if low == low else low
        D2 = D * D
        rate = _series(lamdot_c[:, j], u)
        k_D = _series(charge_c[:, j], u)
        values = ((_series(work_c[:, j], u) - D2 * k_D + s1 + s2 * _series(dl2_c[:, j], u)) * rate, visc, 0.0,
                  D2 * k_D * rate)
        leak_rate = 0.0
        if leaking[j]:
            leak_rate = _leakage_loss(D / (eps[j] * _series(areal_c[:, j], u)), sigma_0[j], field_scale[j])
        for k in range(4):
            value = leak_rate if k == 2 else values[k]
            acc[k] = _B[i] * value if i == 0 else acc[k] + _B[i] * value
    for k in range(4):
        q[k] = h[0] * acc[k]


@njit(**_KERNEL)
def _add_piece(j, x, u0, span, dt, e, paired, tau, G, leaking, sigma_0, field_scale, eps, cap, lam_c, log1_c, log2_c,
               areal_c, c0, c1, c2, form, lamdot_c, work_c, charge_c, dl2_c, e_end, q, total):
    """:func:`_piece_quadratures` of problem j's piece, its viscous stretches at its end into e[:, j] and its integrals
    added to total."""
    _piece_quadratures(j, x, u0, span, dt, e, paired, tau, G, leaking, sigma_0, field_scale, eps, cap, lam_c, log1_c,
                       log2_c, areal_c, c0, c1, c2, form, lamdot_c, work_c, charge_c, dl2_c, e_end, q)
    for c in range(e.shape[0]):
        e[c, j] = e_end[c]
    for k in range(4):
        total[k] += q[k]


@njit(**_KERNEL)
def split_steps(t_dt, origin, scale, e0, cap0, mode0, mode1, corners, paired, tau, G, leaking, sigma_0, field_scale,
                eps, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, lamdot_c, work_c, charge_c, dl2_c, e_out, q_out,
                cap_out, tie):
    """rate._Edge.split_step of every problem j (columns: a step with corners of the edge inside, from the viscous
    stretches e0, the charge cap cap0, in mode0 at its start and mode1 at its end): each corner found (a root of
    :func:`_leave`), the step taken piece by piece. Into e_out the viscous stretches at its end, into q_out (4, m) its
    integrals per volume (:func:`_piece_quadratures`), into cap_out the cap after it. The series span t_dt[j]; the
    step is the part of them from origin[j] over scale[j] (0 and 1: series of the step itself; a ramp's: the step's
    place on it)."""
    K, m = e0.shape
    R = c0.shape[0]
    EMPTY = R + 1
    e = e0.copy()
    done, cap, mode = np.zeros(m), cap0.copy(), mode0.copy()
    at, span = np.zeros(m), np.ones(m)  # (what is left of the step, on the series)
    held, none = np.zeros(m, np.bool_), np.zeros(m)
    v = np.empty(R + 1)
    e_end = np.empty(K)
    q = np.empty(4)
    for j in range(m):
        total = np.zeros(4)
        for _ in range(corners + 1):
            at[j], span[j] = origin[j] + scale[j] * done[j], scale[j] * (1.0 - done[j])
            g1 = _piece(LEAVE, j, 1.0, at, span, t_dt, e, paired, tau, G, held, none, none, none, none, cap, mode,
                        lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie)[0]
            turn = mode[j] != mode1[j] and g1 < 0 and span[j] * t_dt[j] > 0
            frac = 1.0
            if turn:
                g0 = _piece(LEAVE, j, 0.0, at, span, t_dt, e, paired, tau, G, held, none, none, none, none, cap,
                            mode, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie)[0]
                if g0 > 0:  # (else left at its start already: the corner is there, nothing to search)
                    frac = _root(LEAVE, j, g0, g1, 1e-10, at, span, t_dt, e, paired, tau, G, held, none, none, none,
                                 none, cap, mode, lam_c, log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie)
                else:
                    frac = 0.0
            _piece(LEAVE, j, frac, at, span, t_dt, e, paired, tau, G, held, none, none, none, none, cap, mode, lam_c,
                   log1_c, log2_c, areal_c, c0, c1, c2, form, v, tie)
            _add_piece(j, frac, at, span, t_dt, e, paired, tau, G, leaking, sigma_0, field_scale, eps, cap, lam_c,
                       log1_c, log2_c, areal_c, c0, c1, c2, form, lamdot_c, work_c, charge_c, dl2_c, e_end, q, total)
            low = v[_first_lowest(v)]
            level = max(low, 0.0) if low == low else low
            cap[j] = _lower(cap[j], level)
            if turn:  # the mode after the corner: the level it met, or no charge
                md = mode[j]
                on = md if md < R else R
                saved = v[on]
                v[on] = np.inf
                met = _first_lowest(v)
                other = v[met]
                v[on] = saved
                hit_zero = md != EMPTY and abs(saved) <= abs(other - saved)
                mode[j] = _first_lowest(v) if md == EMPTY else (EMPTY if hit_zero else met)
            done[j] = done[j] + frac * (1.0 - done[j])
            if done[j] >= 1.0:
                break
        if done[j] < 1.0:  # more corners than pieces: the rest in one piece
            at[j], span[j] = origin[j] + scale[j] * done[j], scale[j] * (1.0 - done[j])
            _add_piece(j, 1.0, at, span, t_dt, e, paired, tau, G, leaking, sigma_0, field_scale, eps, cap, lam_c,
                       log1_c, log2_c, areal_c, c0, c1, c2, form, lamdot_c, work_c, charge_c, dl2_c, e_end, q, total)
        for k in range(4):
            q_out[k, j] = total[k]
    e_out[:, :] = e
    cap_out[:] = cap
