"""The compiled engine's kernels (numba): the time loop of ``core.stepping``, one call per leg.

Each kernel steps every design's components over all of a leg's steps with the method of
``core.integrate`` (the 5-stage SDIRK4, gamma = 1/4, Newton's method per stage with the exact derivative,
the stage's slope from its solved equation) and the laws of ``core.viscoelastic``, in the order of the
numpy engine: at each stage, Newton's iteration runs over all components of the batch together until
every one has converged, so both engines take the same iterations and agree to the rounding of exp. The
components of a batch are independent, so one iteration's work over them overlaps in the processor
(lanes) instead of waiting on each Newton iteration's exp and divisions in turn. The stretch at every
stage time is an input (the driver's, evaluated by the kinematics layer beforehand), so no material
model is compiled here.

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
def _start(s, y, slopes, dt, rhs, z):
    """A stage's right-hand side and Newton start of every component (rows: designs): the step's start
    plus dt times the stages so far, then the previous stage's slope as a predictor."""
    n, M = y.shape
    for j in range(n):
        h = dt[j]
        hg = h * GAMMA
        for c in range(M):
            if s:
                acc = _A[s, 0] * slopes[0, j, c]
                for q in range(1, s):
                    acc = acc + _A[s, q] * slopes[q, j, c]
                r = y[j, c] + h * acc
                rhs[j, c] = r
                z[j, c] = r + hg * slopes[s - 1, j, c]
            else:
                rhs[j, c] = y[j, c]
                z[j, c] = y[j, c]


@njit(cache=True, nogil=True, error_model="numpy")
def _slopes(s, dt, rhs, z, fz, slopes):
    """The stage's slope from its solved equation, (z - rhs) / (dt gamma), where the step has a length."""
    n, M = z.shape
    for j in range(n):
        hg = dt[j] * GAMMA
        for c in range(M):
            slopes[s, j, c] = (z[j, c] - rhs[j, c]) / hg if hg > 0 else fz[j, c]


@njit(cache=True, nogil=True, error_model="numpy")
def flow(log_lam, tau, G, e, dt, sensitivity, E, e_ends, de, SB, VB):
    """The equal-biaxial branches (viscoelastic.branch_flow, q = 4): log_lam (steps, stages, n) the driven
    ln lambda at the stage times, tau, G and e (n, N), dt (n,). Writes the stage values into E (steps,
    stages, n, N; or (0, ...) to keep none), the step ends into e_ends (steps + 1, n, N), with
    ``sensitivity`` d e_end / d e_start into de (n, N), and at every stage (into SB and VB, (steps, stages,
    n); or (0, ...)) sum G_i (x_i^2 - x_i^-4) (the branches' stress times lambda) and the dissipation rate
    sum G_i (x_i^2 - x_i^-4)^2 / (3 tau_i), as viscoelastic.Branches.stress_and_dissipation forms them."""
    steps = log_lam.shape[0]
    n, N = e.shape
    keep = E.shape[0] > 0
    values = SB.shape[0] > 0
    y = e.copy()
    k_tau = 1.0 / (6.0 * tau)
    slopes = np.empty((_S, n, N))
    dslopes = np.empty((_S, n, N))
    rhs = np.empty((n, N))
    z = np.empty((n, N))
    fz = np.zeros((n, N))
    dfz = np.zeros((n, N))
    last_dz = np.ones((n, N))
    de[:, :] = 1.0
    e_ends[0] = y
    for k in range(steps):
        for s in range(_S):
            _start(s, y, slopes, dt, rhs, z)
            for _ in range(NEWTON_ITERATIONS):
                done = True
                for j in range(n):
                    L = log_lam[k, s, j]
                    hg = dt[j] * GAMMA
                    for i in range(N):
                        x = np.exp(L - z[j, i])
                        x2 = x * x
                        xq = 1.0 / (x2 * x2)
                        f = (x2 - xq) * k_tau[j, i]
                        df = -(2.0 * x2 + 4.0 * xq) * k_tau[j, i]
                        step = (z[j, i] - rhs[j, i] - hg * f) / (1.0 - hg * df)
                        zz = z[j, i] - step
                        z[j, i] = zz
                        fz[j, i] = f
                        dfz[j, i] = df
                        if not abs(step) <= NEWTON_RTOL * (1.0 + abs(zz)):
                            done = False
                if done:
                    break
            _slopes(s, dt, rhs, z, fz, slopes)
            if keep:
                E[k, s] = z
            if values:
                for j in range(n):
                    L = log_lam[k, s, j]
                    acc_s = 0.0
                    acc_v = 0.0
                    for i in range(N):
                        x = np.exp(L - z[j, i])
                        x2 = x * x
                        d = x2 - 1.0 / (x2 * x2)
                        acc_s += G[j, i] * d
                        acc_v += G[j, i] * (d * d) / (3.0 * tau[j, i])
                    SB[k, s, j] = acc_s
                    VB[k, s, j] = acc_v
            if sensitivity:
                for j in range(n):
                    h = dt[j]
                    hg = h * GAMMA
                    for i in range(N):
                        drhs = 1.0
                        for q in range(s):
                            drhs = drhs + h * _A[s, q] * dslopes[q, j, i]
                        dz = drhs / (1.0 - hg * dfz[j, i])
                        dslopes[s, j, i] = dfz[j, i] * dz
                        last_dz[j, i] = dz
        y[:, :] = z
        e_ends[k + 1] = y
        if sensitivity:
            for j in range(n):
                for i in range(N):
                    de[j, i] = de[j, i] * last_dz[j, i]


@njit(cache=True, nogil=True, error_model="numpy")
def paired_flow(log1, log2, tau, e, dt, E, e_ends):
    """Branches with two viscous stretches each, flowing isotropically (viscoelastic.PlanarBranches.flow):
    log1, log2 (steps, stages, n) ln lambda1 and ln lambda2 at the stage times, tau (n, N), e (n, 2 N) (the
    first stretches, then the second). Writes E and e_ends as :func:`flow` does."""
    steps = log1.shape[0]
    n, N = tau.shape
    keep = E.shape[0] > 0
    y = e.copy()
    k_tau = 1.0 / (6.0 * tau)
    slopes = np.empty((_S, n, 2 * N))
    rhs = np.empty((n, 2 * N))
    z = np.empty((n, 2 * N))
    fz = np.zeros((n, 2 * N))
    e_ends[0] = y
    for k in range(steps):
        for s in range(_S):
            _start(s, y, slopes, dt, rhs, z)
            for _ in range(NEWTON_ITERATIONS):
                done = True
                for j in range(n):
                    L1 = log1[k, s, j]
                    L2 = log2[k, s, j]
                    hg = dt[j] * GAMMA
                    for i in range(N):
                        kt = k_tau[j, i]
                        z1 = z[j, i]
                        z2 = z[j, N + i]
                        x1 = np.exp(2.0 * (L1 - z1))
                        x2 = np.exp(2.0 * (L2 - z2))
                        x3 = 1.0 / (x1 * x2)
                        f1 = (2.0 * x1 - x2 - x3) * kt
                        f2 = (2.0 * x2 - x1 - x3) * kt
                        J11 = (-4.0 * x1 - 2.0 * x3) * kt
                        J12 = (2.0 * x2 - 2.0 * x3) * kt
                        J21 = (2.0 * x1 - 2.0 * x3) * kt
                        J22 = (-4.0 * x2 - 2.0 * x3) * kt
                        q1 = z1 - rhs[j, i] - hg * f1
                        q2 = z2 - rhs[j, N + i] - hg * f2
                        a11, a12, a21, a22 = 1.0 - hg * J11, -hg * J12, -hg * J21, 1.0 - hg * J22
                        det = a11 * a22 - a12 * a21
                        st1 = (a22 * q1 - a12 * q2) / det
                        st2 = (a11 * q2 - a21 * q1) / det
                        z1 = z1 - st1
                        z2 = z2 - st2
                        z[j, i] = z1
                        z[j, N + i] = z2
                        fz[j, i] = f1
                        fz[j, N + i] = f2
                        if not (abs(st1) <= NEWTON_RTOL * (1.0 + abs(z1)) and abs(st2) <= NEWTON_RTOL * (1.0 + abs(z2))):
                            done = False
                if done:
                    break
            _slopes(s, dt, rhs, z, fz, slopes)
            if keep:
                E[k, s] = z
        y[:, :] = z
        e_ends[k + 1] = y


@njit(cache=True, nogil=True, error_model="numpy")
def leak(areal, sigma_0, field_scale, eps, D0, dt, Dst, D_ends):
    """The charge leaking through the film (viscoelastic.Leakage.displacement_rate): areal (steps, stages, n)
    the areal stretch at the stage times, sigma_0, field_scale, eps, D0, dt (n,). Writes the stage values
    into Dst (steps, stages, n; or (0, ...)) and the step ends into D_ends (steps + 1, n)."""
    steps = areal.shape[0]
    n = D0.shape[0]
    keep = Dst.shape[0] > 0
    y = D0.copy().reshape((n, 1))
    slopes = np.empty((_S, n, 1))
    rhs = np.empty((n, 1))
    z = np.empty((n, 1))
    fz = np.zeros((n, 1))
    D_ends[0] = D0
    for k in range(steps):
        for s in range(_S):
            _start(s, y, slopes, dt, rhs, z)
            for _ in range(NEWTON_ITERATIONS):
                done = True
                for j in range(n):
                    hg = dt[j] * GAMMA
                    zj = z[j, 0]
                    E = zj / (eps[j] * areal[k, s, j])
                    sig = sigma_0[j] * np.exp(abs(E) / field_scale[j])
                    f = -sig * zj / eps[j]
                    df = -(sig / eps[j]) * (1.0 + abs(E) / field_scale[j])
                    step = (zj - rhs[j, 0] - hg * f) / (1.0 - hg * df)
                    zj = zj - step
                    z[j, 0] = zj
                    fz[j, 0] = f
                    if not abs(step) <= NEWTON_RTOL * (1.0 + abs(zj)):
                        done = False
                if done:
                    break
            _slopes(s, dt, rhs, z, fz, slopes)
            if keep:
                Dst[k, s] = z[:, 0]
        y[:, :] = z
        D_ends[k + 1] = y[:, 0]
