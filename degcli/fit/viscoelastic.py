"""Fitting viscoelastic branches to a relaxation or cyclic tensile test: time, stretch and nominal stress.

The film's equilibrium spring (its hyperelastic model, from a config) is held; the branches carry what it
does not, ``stress - s_eq(stretch)``. Branch i (``core.viscoelastic``: a neo-Hookean spring G_i and a
dashpot tau_i, the load case's law; in pure shear the cycle's own, two viscous stretches and the isotropic
flow) adds ``G_i phi(t; tau_i)`` to the stress, where ``phi``, its stress per unit modulus, depends on tau_i
and the stretch history alone; the stretch is taken linear in time between samples and the branch relaxed
at the first sample.

So the stress is linear in the moduli: for given relaxation times the moduli are a non-negative linear
least-squares fit (``scipy.optimize.nnls``). The starts come from such a fit over a grid of relaxation
times spanning the test; then moduli and log relaxation times are fitted together by bounded least
squares (``scipy.optimize.least_squares``), each Jacobian one batch integration of all the branches and
their perturbed twins. Standard errors: sigma^2 (J^T J)^-1 at the optimum.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, ParameterError
from ..core.integrate import sdirk_step
from ..core.viscoelastic import branch_flow, branch_stress_per_modulus

#: the most branches a fit takes
MAX_BRANCHES = 8


@dataclass(frozen=True)
class BranchFit:
    """Fitted branches: moduli [Pa] and relaxation times [s] with standard errors, RMSE [Pa], R^2 of the
    branches' stress, the load case, points, seconds, warnings."""

    case: str
    shear_moduli_Pa: list
    relaxation_times_s: list
    stderr_shear_moduli_Pa: list
    stderr_relaxation_times_s: list
    rmse_Pa: float
    r2: float
    points: int
    seconds: float
    model_stress_Pa: np.ndarray = field(repr=False)
    warnings: list = field(default_factory=list)


def branch_responses(time_s, stretch, relaxation_times_s, case="uniaxial", substeps: int = 2):
    """phi: each branch's nominal stress per unit shear modulus at the sample times, (samples, branches),
    for a stretch history linear between the samples, each branch relaxed at the first sample."""
    t = np.asarray(time_s, float)
    lam = np.asarray(stretch, float)
    tau = np.atleast_1d(np.asarray(relaxation_times_s, float))
    if case == "planar":
        return _planar_responses(t, lam, tau, substeps)
    e = np.full(tau.shape, np.log(lam[0]))
    out = np.empty((t.size, tau.size))
    out[0] = branch_stress_per_modulus(lam[0] / np.exp(e), e, case)
    for k in range(t.size - 1):
        t0, dt = t[k], (t[k + 1] - t[k]) / substeps
        rate = (np.log(lam[k + 1]) - np.log(lam[k])) / (t[k + 1] - t[k])  # ln lam linear in time here

        def system(ti, k=k, rate=rate):
            log_lam = np.log(lam[k]) + rate * (ti - t[k])
            return lambda e_: branch_flow(np.exp(log_lam - e_), tau, case)

        for j in range(substeps):
            (e,), _, _ = sdirk_step([system], [e], t0 + j * dt, dt)
        out[k + 1] = branch_stress_per_modulus(lam[k + 1] / np.exp(e), e, case)
    return out


def _planar_responses(t, lam, tau, substeps: int):
    """:func:`branch_responses` of a pure-shear test (lambda2 = 1 held): the branches of the cycle in pure
    shear, two viscous stretches each and the isotropic flow (``core.viscoelastic.PlanarBranches``), so that
    a fit and the cycle use one law."""
    from ..core.kinematics import PureShear
    from ..core.viscoelastic import PlanarBranches

    b = PlanarBranches(np.ones(tau.size), tau, PureShear(1.0))
    e = b.relaxed(lam[0])

    def per_modulus(x, e_):
        x1, _, x3 = b._squares(x, e_)
        return (x1 - x3) / x  # a branch's nominal stress along 1 per unit shear modulus

    out = np.empty((t.size, tau.size))
    out[0] = per_modulus(lam[0], e)
    for k in range(t.size - 1):
        t0, dt = t[k], (t[k + 1] - t[k]) / substeps
        rate = (np.log(lam[k + 1]) - np.log(lam[k])) / (t[k + 1] - t[k])  # ln lam linear in time here

        def system(ti, k=k, rate=rate):
            lam_t = np.exp(np.log(lam[k]) + rate * (ti - t[k]))
            return lambda e_: b.flow(lam_t, e_)

        for j in range(substeps):
            (e,), _, _ = sdirk_step([system], [e], t0 + j * dt, dt)
        out[k + 1] = per_modulus(lam[k + 1], e)
    return out


def fit_branches(time_s, stretch, stress_Pa, equilibrium, case="uniaxial", branches: int = 3,
                 substeps: int = 2, source: str = "the data") -> BranchFit:
    """Fit ``branches`` viscoelastic branches to a test (arrays over its samples, time increasing) beside
    the equilibrium spring ``equilibrium`` (a :class:`~degcli.core.materials.Hyperelastic`). Raises
    ConfigError when the data cannot determine them."""
    from scipy.optimize import least_squares, nnls

    t0 = _time.perf_counter()
    t, lam, s = (np.asarray(x, float) for x in (time_s, stretch, stress_Pa))
    N = int(branches)
    if not 1 <= N <= MAX_BRANCHES:
        raise ParameterError(lambda p: f"{p('branches')}: need 1 to {MAX_BRANCHES} branches, got {N}")
    if t.size < 2 * N + 3:
        raise ConfigError(f"{source}: {t.size} points cannot determine {N} branches (2 parameters each); give more")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) + 1
        raise ConfigError(f"{source}: time must increase from sample to sample (sample {k + 1} does not)")
    if np.ptp(lam) < 1e-3:
        raise ConfigError(f"{source}: the stretch hardly changes (by {np.ptp(lam):.2g}): the test excites no branch")
    carried = s - np.ravel(equilibrium.stress(lam, case))
    scale = max(float(np.max(np.abs(s))), 1e-30)
    if float(np.max(np.abs(carried))) < 1e-6 * scale:
        raise ConfigError(f"{source}: the stress is the equilibrium spring's alone: the data show no viscoelasticity")

    span = float(t[-1] - t[0])
    step = float(np.min(np.diff(t)))
    grid = np.geomspace(max(step / 3.0, span * 1e-5), 10.0 * span, 36)
    phi = branch_responses(t, lam, grid, case, substeps)
    w, _ = nnls(phi, carried)
    picks = _starts(grid, w, N)
    theta0 = np.concatenate([np.maximum(nnls(branch_responses(t, lam, picks, case, substeps), carried)[0],
                                        1e-6 * scale), np.log(picks)])
    h = 1e-6
    cache = {}

    def responses(log_tau):
        key = tuple(np.round(log_tau, 15))
        if key not in cache:
            tau = np.exp(log_tau)
            both = branch_responses(t, lam, np.concatenate([tau, tau * np.exp(h)]), case, substeps)
            cache.clear()
            cache[key] = (both[:, :N], (both[:, N:] - both[:, :N]) / h)
        return cache[key]

    def fun(theta):
        G, log_tau = theta[:N], theta[N:]
        return (responses(log_tau)[0] @ G - carried) / scale

    def jac(theta):
        G, log_tau = theta[:N], theta[N:]
        p, dp = responses(log_tau)
        return np.hstack([p, dp * G]) / scale

    lower = np.concatenate([np.zeros(N), np.full(N, np.log(step / 30.0))])
    upper = np.concatenate([np.full(N, np.inf), np.full(N, np.log(100.0 * span))])
    sol = least_squares(fun, np.clip(theta0, lower, upper), jac=jac, bounds=(lower, upper), x_scale="jac",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    G, log_tau = sol.x[:N], sol.x[N:]
    order = np.argsort(log_tau)
    G, log_tau = G[order], log_tau[order]
    model = responses(sol.x[N:])[0][:, order] @ G
    resid = model - carried
    dof = max(t.size - 2 * N, 1)
    sigma2 = float(resid @ resid) / dof
    J = jac(np.concatenate([G, log_tau])) * scale
    problem = _undetermined(G, log_tau, J, scale, N)
    if problem:
        raise ParameterError(lambda p: f"{source}: the data cannot determine {N} branches: {problem}"
                             + (f"; fit fewer ({p('branches')})" if N > 1 else ""))
    cov = sigma2 * np.linalg.pinv(J.T @ J)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    tau = np.exp(log_tau)
    ss_tot = float(np.sum((carried - carried.mean()) ** 2))
    warnings = _time_warnings(t, tau)
    return BranchFit(case, [float(x) for x in G], [float(x) for x in tau], [float(x) for x in se[:N]],
                     [float(x) for x in tau * se[N:]], float(np.sqrt(np.mean(resid**2))),
                     1.0 - float(resid @ resid) / ss_tot if ss_tot > 0 else float("nan"), int(t.size),
                     _time.perf_counter() - t0, model + np.ravel(equilibrium.stress(lam, case)), warnings)


def _starts(grid, weights, N):
    """N relaxation times to start from: the weighted centres of the NNLS grid fit's clusters, the
    heaviest first; spread over the grid where it found fewer."""
    idx = np.flatnonzero(weights > 0)
    clusters, current = [], []
    for i in idx:
        if current and i > current[-1] + 1:
            clusters.append(current)
            current = []
        current.append(i)
    if current:
        clusters.append(current)
    centres = [float(np.exp(np.average(np.log(grid[c]), weights=weights[c]))) for c in clusters]
    mass = [float(weights[c].sum()) for c in clusters]
    picked = [c for _, c in sorted(zip(mass, centres), reverse=True)][:N]
    spare = list(np.geomspace(grid[2], grid[-8], N + 2)[1:-1])
    while len(picked) < N:
        cand = max(spare, key=lambda x: min(abs(np.log(x / p)) for p in picked) if picked else 1.0)
        spare.remove(cand)
        picked.append(cand)
    return np.sort(np.array(picked))


def _undetermined(G, log_tau, J, scale, N) -> str | None:
    if np.any(G <= 1e-9 * max(float(np.max(G)), 1e-30)):
        k = int(np.argmin(G))
        return f"branch {k} has no stiffness left (G = {G[k]:.3g} Pa)"
    gaps = np.diff(log_tau)
    if gaps.size and np.min(gaps) < 0.05:
        k = int(np.argmin(gaps))
        return f"branches {k} and {k + 1} relax at the same time ({np.exp(log_tau[k]):.3g} s)"
    sv = np.linalg.svd(J / np.maximum(np.linalg.norm(J, axis=0), 1e-300), compute_uv=False)
    if sv[-1] < 1e-10 * sv[0]:
        return "their moduli and relaxation times trade off against each other (a rank-deficient fit)"
    return None


def _time_warnings(t, tau) -> list[str]:
    """The branches whose relaxation time the test cannot resolve: shorter than its sampling step, or longer
    than the test itself."""
    t = np.asarray(t, float)
    span, step = float(t[-1] - t[0]), float(np.min(np.diff(t)))
    out = []
    for k, x in enumerate(np.asarray(tau, float)):
        if x < step:
            out.append(f"branch {k}: its relaxation time {x:.3g} s is shorter than the sampling ({step:.3g} s): "
                       "it is poorly resolved")
        if x > span:
            out.append(f"branch {k}: its relaxation time {x:.3g} s is longer than the test ({span:.3g} s): it is "
                       "poorly resolved")
    return out
