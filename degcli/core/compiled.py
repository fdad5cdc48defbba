"""The compiled engine's kernels (numba): the time loop of ``core.stepping``, one call per leg.

Each kernel steps every design's components over all of a leg's steps with the method of
``core.integrate`` (the 5-stage SDIRK4, gamma = 1/4, Newton's method per stage with the exact derivative,
the stage's slope from its solved equation) and the laws of ``core.viscoelastic``, in the same order of
operations as the numpy engine, so the two agree to rounding. The stretch at every stage time is an input
(the driver's, evaluated by the kinematics layer beforehand), so no material model is compiled here.

Imported only by ``core.stepping`` when the compiled engine runs: numba is not imported otherwise.
Kernels are cached on disk (numba's ``cache=True``): a process pays compilation once per machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .integrate import A, GAMMA, NEWTON_ITERATIONS, NEWTON_RTOL

_S = len(A)
_A = np.zeros((_S, _S))
for _i, _row in enumerate(A):
    _A[_i, : len(_row)] = _row


@njit(cache=True, nogil=True, error_model="numpy")
def _biaxial_rate(L, z, k):
    """de/dt of an equal-biaxial branch (viscoelastic.branch_flow, q = 4) and its derivative in e."""
    x = np.exp(L - z)
    x2 = x * x
    xq = 1.0 / (x2 * x2)
    return (x2 - xq) * k, -(2.0 * x2 + 4.0 * xq) * k


@njit(cache=True, nogil=True, error_model="numpy")
def flow(log_lam, tau, e, dt, sensitivity, E, e_ends, de):
    """The equal-biaxial branches: log_lam (steps, stages, n) the driven ln lambda at the stage times, tau and
    e (n, N), dt (n,). Writes the stage values into E (steps, stages, n, N; or (0, ...) to keep none), the
    step ends into e_ends (steps + 1, n, N) and, with ``sensitivity``, d e_end / d e_start into de (n, N)."""
    steps = log_lam.shape[0]
    n, N = e.shape
    keep = E.shape[0] > 0
    slopes = np.empty(_S)
    dslopes = np.empty(_S)
    for j in range(n):
        h = dt[j]
        hg = h * GAMMA
        for i in range(N):
            k_tau = 1.0 / (6.0 * tau[j, i])
            y = e[j, i]
            d = 1.0
            e_ends[0, j, i] = y
            for k in range(steps):
                last_dz = 1.0
                for s in range(_S):
                    L = log_lam[k, s, j]
                    if s:
                        acc = _A[s, 0] * slopes[0]
                        for q in range(1, s):
                            acc = acc + _A[s, q] * slopes[q]
                        rhs = y + h * acc
                        z = rhs + hg * slopes[s - 1]
                    else:
                        rhs = y
                        z = y
                    fz = 0.0
                    dfz = 0.0
                    for _ in range(NEWTON_ITERATIONS):
                        fz, dfz = _biaxial_rate(L, z, k_tau)
                        step = (z - rhs - hg * fz) / (1.0 - hg * dfz)
                        z = z - step
                        if abs(step) <= NEWTON_RTOL * (1.0 + abs(z)):
                            break
                    if hg > 0:
                        fz = (z - rhs) / hg
                    slopes[s] = fz
                    if keep:
                        E[k, s, j, i] = z
                    if sensitivity:
                        drhs = 1.0
                        for q in range(s):
                            drhs = drhs + h * _A[s, q] * dslopes[q]
                        dz = drhs / (1.0 - hg * dfz)
                        dslopes[s] = dfz * dz
                        last_dz = dz
                y = z
                d = d * last_dz
                e_ends[k + 1, j, i] = y
            de[j, i] = d


@njit(cache=True, nogil=True, error_model="numpy")
def paired_flow(log1, log2, tau, e, dt, E, e_ends):
    """Branches with two viscous stretches each, flowing isotropically (viscoelastic.PlanarBranches.flow):
    log1, log2 (steps, stages, n) ln lambda1 and ln lambda2 at the stage times, tau (n, N), e (n, 2 N) (the
    first stretches, then the second). Writes E and e_ends as :func:`flow` does."""
    steps = log1.shape[0]
    n, N = tau.shape
    keep = E.shape[0] > 0
    s1 = np.empty(_S)
    s2 = np.empty(_S)
    for j in range(n):
        h = dt[j]
        hg = h * GAMMA
        for i in range(N):
            k_tau = 1.0 / (6.0 * tau[j, i])
            u = e[j, i]
            v = e[j, N + i]
            e_ends[0, j, i] = u
            e_ends[0, j, N + i] = v
            for k in range(steps):
                for s in range(_S):
                    if s:
                        acc1 = _A[s, 0] * s1[0]
                        acc2 = _A[s, 0] * s2[0]
                        for q in range(1, s):
                            acc1 = acc1 + _A[s, q] * s1[q]
                            acc2 = acc2 + _A[s, q] * s2[q]
                        r1 = u + h * acc1
                        r2 = v + h * acc2
                        z1 = r1 + hg * s1[s - 1]
                        z2 = r2 + hg * s2[s - 1]
                    else:
                        r1 = u
                        r2 = v
                        z1 = u
                        z2 = v
                    f1 = 0.0
                    f2 = 0.0
                    for _ in range(NEWTON_ITERATIONS):
                        x1 = np.exp(2.0 * (log1[k, s, j] - z1))
                        x2 = np.exp(2.0 * (log2[k, s, j] - z2))
                        x3 = 1.0 / (x1 * x2)
                        f1 = (2.0 * x1 - x2 - x3) * k_tau
                        f2 = (2.0 * x2 - x1 - x3) * k_tau
                        J11 = (-4.0 * x1 - 2.0 * x3) * k_tau
                        J12 = (2.0 * x2 - 2.0 * x3) * k_tau
                        J21 = (2.0 * x1 - 2.0 * x3) * k_tau
                        J22 = (-4.0 * x2 - 2.0 * x3) * k_tau
                        q1 = z1 - r1 - hg * f1
                        q2 = z2 - r2 - hg * f2
                        a11, a12, a21, a22 = 1.0 - hg * J11, -hg * J12, -hg * J21, 1.0 - hg * J22
                        det = a11 * a22 - a12 * a21
                        st1 = (a22 * q1 - a12 * q2) / det
                        st2 = (a11 * q2 - a21 * q1) / det
                        z1 = z1 - st1
                        z2 = z2 - st2
                        if abs(st1) <= NEWTON_RTOL * (1.0 + abs(z1)) and abs(st2) <= NEWTON_RTOL * (1.0 + abs(z2)):
                            break
                    if hg > 0:
                        f1 = (z1 - r1) / hg
                        f2 = (z2 - r2) / hg
                    s1[s] = f1
                    s2[s] = f2
                    if keep:
                        E[k, s, j, i] = z1
                        E[k, s, j, N + i] = z2
                u = z1
                v = z2
                e_ends[k + 1, j, i] = u
                e_ends[k + 1, j, N + i] = v


@njit(cache=True, nogil=True, error_model="numpy")
def leak(areal, sigma_0, field_scale, eps, D0, dt, Dst, D_ends):
    """The charge leaking through the film (viscoelastic.Leakage.displacement_rate): areal (steps, stages, n)
    the areal stretch at the stage times, sigma_0, field_scale, eps, D0, dt (n,). Writes the stage values
    into Dst (steps, stages, n; or (0, ...)) and the step ends into D_ends (steps + 1, n)."""
    steps = areal.shape[0]
    n = D0.shape[0]
    keep = Dst.shape[0] > 0
    slopes = np.empty(_S)
    for j in range(n):
        h = dt[j]
        hg = h * GAMMA
        y = D0[j]
        D_ends[0, j] = y
        for k in range(steps):
            for s in range(_S):
                if s:
                    acc = _A[s, 0] * slopes[0]
                    for q in range(1, s):
                        acc = acc + _A[s, q] * slopes[q]
                    rhs = y + h * acc
                    z = rhs + hg * slopes[s - 1]
                else:
                    rhs = y
                    z = y
                fz = 0.0
                for _ in range(NEWTON_ITERATIONS):
                    E = z / (eps[j] * areal[k, s, j])
                    sig = sigma_0[j] * np.exp(abs(E) / field_scale[j])
                    fz = -sig * z / eps[j]
                    dfz = -(sig / eps[j]) * (1.0 + abs(E) / field_scale[j])
                    step = (z - rhs - hg * fz) / (1.0 - hg * dfz)
                    z = z - step
                    if abs(step) <= NEWTON_RTOL * (1.0 + abs(z)):
                        break
                if hg > 0:
                    fz = (z - rhs) / hg
                slopes[s] = fz
                if keep:
                    Dst[k, s, j] = z
            y = z
            D_ends[k + 1, j] = y
