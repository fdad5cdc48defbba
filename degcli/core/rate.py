"""Cycles run in time: the leg vocabulary of a rate-dependent film, and its periodic steady state.

A rate-dependent film (``core.viscoelastic``: branches and leakage) carries, besides (lam, D), the
log viscous stretch ``e_i = ln xi_i`` of each branch. The driver prescribes the stretch against time
(a :class:`Ramp` per leg); the circuit sets the charge: held (open circuit: leakage alone moves
it), or drawn off along the edge of the allowable region. Every quantity is integrated in time with
``core.integrate`` (all designs of a batch step together, each with its own step size), and every
leg reports, per design, the work done ON the film [J]

- mechanical ``V0 * integral 2 s lam_dot dt``, with ``s = s_eq + sum_i s_i - D^2 / (eps lam^5)``,
- electrical ``integral phi I_circuit dt``, and the energies dissipated in it (viscous, leakage) [J],

so that over any leg ``mechanical + electrical = V0 (W(end) - W(start)) + dissipated``.

Where lambda2 follows from lambda1 (equal-biaxial, pure shear, a uniaxial strip's width traced along a
leg: ``cycles.in_time``), the branches' flow depends on the stretch history alone, not on the charge, so
the state a cycle maps onto itself (its periodic steady state) is a fixed point of the one-cycle map of
the viscous stretches, solved by Newton's method with the exact derivative of the discrete map
(:func:`periodic_steady_state`), with repetition as the fallback.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from . import limits
from .arrays import first_true, per_design, running_min
from .integrate import B
from .legs import CURVE_NAMES, Leg
from .membrane import Membrane
from .roots import find_root
from .stepping import (
    compiled_engine,
    held_compiled,
    march_compiled,
    open_circuit_end_compiled,
    ramp_at_stages,
    roots_in_steps,
    series_coefficients,
    split_steps_compiled,
    stage_integrals_compiled,
    stage_times,
    steady_state_compiled,
    step_leg,
)
from .viscoelastic import Branches, Leakage, PlanarBranches

#: time steps per leg (all designs): the harvest changes by < 1e-7 relative when it is doubled (tests)
DEFAULT_STEPS = 160
#: the periodic steady state: |change of ln xi over one cycle| below this (a relative change of xi)
STEADY_TOL = 1e-11
#: the steady state of a film the cycle is started from, for cycles_to_steady_state [-]
STEADY_REPORT_TOL = 1e-9


@dataclass(frozen=True)
class Ramp:
    """The stretch of one leg against time, per design: from ``lam_from`` at ``start_s`` to ``lam_to`` after
    ``duration_s``, linear in time or a half cosine (zero rate at both ends). Arrays (n,)."""

    start_s: np.ndarray
    duration_s: np.ndarray
    lam_from: np.ndarray
    lam_to: np.ndarray
    cosine: np.ndarray

    def __post_init__(self):
        d = np.asarray(self.duration_s, float)
        object.__setattr__(self, "_per_s", np.divide(1.0, d, out=np.zeros(d.shape), where=d > 0))  # 0 for none
        object.__setattr__(self, "_cosine", bool(np.asarray(self.cosine).any()))  # (the method: no numpy wrapper)
        span = np.asarray(self.lam_to, float) - self.lam_from
        object.__setattr__(self, "_span", span)
        object.__setattr__(self, "_rate", span * self._per_s)  # a linear ramp's (constant) rate

    def at(self, t):
        """(stretch [-], stretch rate [1/s]) at times t [s] (shape (n,) or (points, n)); a leg of no
        duration stays at its start."""
        return self._at(t, True)

    def stretch(self, t):
        """The stretch [-] at times t [s]: :meth:`at`'s first, without the rate."""
        return self._at(t, False)[0]

    def _at(self, t, rate: bool):
        u = np.minimum(np.maximum((t - self.start_s) * self._per_s, 0.0), 1.0)  # np.clip's wrapper costs more
        span = self._span
        if not self._cosine:
            return self.lam_from + span * u, (self._rate + 0.0 * u) if rate else None
        p = np.where(self.cosine, 0.5 * (1.0 - np.cos(np.pi * u)), u)
        if not rate:
            return self.lam_from + span * p, None
        dp = np.where(self.cosine, 0.5 * np.pi * np.sin(np.pi * u), 1.0)
        return self.lam_from + span * p, span * dp * self._per_s

    def take(self, idx) -> "Ramp":
        return Ramp(*(np.asarray(x)[idx] for x in (self.start_s, self.duration_s, self.lam_from, self.lam_to,
                                                  self.cosine)))


def cycle_ramps(spec, n: int) -> tuple[Ramp, Ramp]:
    """The stretch (a -> b over the first ``stretch_fraction`` of the period) and the relaxation (back to
    lambda_min over the rest) of a spec broadcast to (n,)."""
    period = 1.0 / spec.frequency_Hz
    t_s = spec.stretch_fraction * period
    cos = np.asarray(spec.cosine_profile, bool) * np.ones(n, bool)
    return (Ramp(np.zeros(n), t_s, spec.lambda_min, spec.lambda_m, cos),
            Ramp(t_s, period - t_s, spec.lambda_m, spec.lambda_min, cos))


def _branches(G, tau, membrane: Membrane):
    """Branches of section 7 for an equal-biaxial film, with two viscous stretches each (section 9) otherwise."""
    if membrane.loading.symmetric:
        return Branches(G, tau)
    return PlanarBranches(G, tau, membrane.loading)


def branches_of(membrane: Membrane, n: int):
    """The membrane's branches broadcast to (n, branches) (none: zero branches)."""
    b = membrane.branches
    if b is None or b.count == 0:
        return _branches(np.zeros((n, 0)), np.ones((n, 0)), membrane)
    G = np.broadcast_to(b.shear_moduli_Pa, (n, b.count)).copy()
    tau = np.broadcast_to(b.relaxation_times_s, (n, b.count)).copy()
    return _branches(G, tau, membrane)


def branch_stresses(branches, lam, e):
    """The branches' nominal stress along 1 and along 2 at (lam, e) [Pa] (zero without branches)."""
    if not branches.count:
        zero = 0.0 * np.asarray(lam, float)
        return zero, zero
    return branches.stresses(lam, e)


def leakage_of(membrane: Membrane, n: int) -> Leakage | None:
    lk = membrane.leakage
    if lk is None or not np.asarray(lk.active).any():
        return None
    return Leakage(per_design(lk.sigma_0_S_per_m, n), per_design(lk.field_scale_V_per_m, n))


# --- the one-cycle map of the branches and its fixed point ------------------------------------


def per_ramp_branches(branches, ramps) -> tuple:
    """The branches of each ramp: one for all, or a sequence of one per ramp (a free width traces its own lambda2
    along each)."""
    return tuple(branches) if isinstance(branches, (tuple, list)) else (branches,) * len(ramps)


def cycle_map(branches: Branches, ramps, e0, steps: int = DEFAULT_STEPS, sensitivity: bool = True):
    """The viscous stretches after one cycle from ``e0`` (n, branches), and their derivative in e0
    (each branch depends on its own start alone)."""
    e = np.array(e0, float)
    de = np.ones_like(e)
    per_ramp = per_ramp_branches(branches, ramps)
    sensitivity = sensitivity and not per_ramp[0].paired  # coupled pairs: their derivative by differences
    for b, ramp in zip(per_ramp, ramps):
        tr = step_leg(b, ramp, ramp.start_s, ramp.duration_s / steps, steps, e, sensitivity=sensitivity,
                      stages=False)
        e = tr.e_ends[-1]
        if sensitivity:
            de = de * tr.sensitivity
    return e, de


@dataclass(frozen=True)
class SteadyState:
    """The periodic steady state of a batch: the viscous stretches at the start of a cycle (``e``,
    ln xi, (n, branches)), whether it was found (n,), the last change over one cycle (n,), the
    map's contraction per cycle at it (n, branches), the iterations taken and how."""

    e: np.ndarray
    found: np.ndarray
    change: np.ndarray
    contraction: np.ndarray
    iterations: int
    method: str


def linear_guess(branches: Branches, ramps):
    """The viscous stretches at the start of a steady cycle of linear Maxwell branches (small strains:
    d ln xi / dt = (ln lam - ln xi) / tau, ln lam taken linear in time on each leg): a start for Newton's
    method, close for slow and fast branches alike (n, branches)."""
    up, down = ramps
    branches = per_ramp_branches(branches, ramps)[0]  # (the stretch's: its stretches are the guess's)
    tau = branches.relaxation_times_s
    t1, t2 = up.duration_s[:, None], down.duration_s[:, None]

    def guess(lo, hi):
        r1, r2 = (hi - lo) / t1, (lo - hi) / t2
        e1, e2 = np.exp(-t1 / tau), np.exp(-t2 / tau)
        lag = (r2 * tau * (1 - e2) + e2 * r1 * tau * (1 - e1)) / (1 - e1 * e2)  # ln lam - ln xi at a
        return lo - lag

    first = guess(np.log(up.lam_from)[:, None], np.log(up.lam_to)[:, None])
    if not branches.paired:
        return first
    # small strains decouple the isotropic flow: each direction its own linear Maxwell element
    L = branches.loading
    second = guess(np.log(L.transverse_stretch(up.lam_from))[:, None], np.log(L.transverse_stretch(up.lam_to))[:, None])
    return np.concatenate([first, second], axis=-1)


def periodic_steady_state(branches: Branches, ramps, e_start, steps: int = DEFAULT_STEPS,
                          tol: float = STEADY_TOL, newton_iterations: int = 20,
                          repetitions: int = 200, guess: bool = True) -> SteadyState:
    """Solve P(e) = e for the one-cycle map P of the viscous stretches: Newton's method (P's exact
    derivative) from the linear branches' steady state (:func:`linear_guess`; from ``e_start`` without
    ``guess`` or where it has none), then plain repetition of the cycle for any branch Newton leaves
    unsettled. branches: one for every ramp, or one per ramp (:func:`per_ramp_branches`)."""
    paired = per_ramp_branches(branches, ramps)[0].paired
    e = np.array(e_start, float)
    n = e.shape[0]
    if e.shape[1] == 0:
        return SteadyState(e, np.ones(n, bool), np.zeros(n), np.zeros((n, 0)), 0, "none")
    if guess:
        start = linear_guess(branches, ramps)
        e = np.where(np.isfinite(start), start, e)
    if not paired and compiled_engine() and not isinstance(branches, (tuple, list)):  # every step in one call
        ramp_stretch = [ramp_at_stages(ramp, ramp.start_s, ramp.duration_s / steps, steps, n) for ramp in ramps]
        e, found, change, contraction, it, repeated = steady_state_compiled(
            branches, ramp_stretch, [ramp.duration_s / steps for ramp in ramps], e, tol, newton_iterations, repetitions)
        return SteadyState(e, found, change, contraction, it, "newton, then repetition" if repeated else "newton")
    it = 0
    for it in range(1, newton_iterations + 1):
        P, dP = (cycle_map(branches, ramps, e, steps) if not paired
                 else _paired_map(branches, ramps, e, steps))
        F = P - e
        change = np.max(np.abs(F), axis=1)
        if np.all(change < tol):
            return SteadyState(P, np.ones(n, bool), change, _contraction(dP), it, "newton")
        step = F / (dP - 1.0) if not paired else _paired_newton(F, dP)
        bad = ~np.isfinite(step)
        e = np.where(bad, P, e - np.clip(step, -1.0, 1.0))  # a wild step is held to a factor e in xi
    method = "newton, then repetition"
    for r in range(repetitions):
        P, dP = (cycle_map(branches, ramps, e, steps) if not paired
                 else _paired_map(branches, ramps, e, steps))
        change = np.max(np.abs(P - e), axis=1)
        e = P
        if np.all(change < tol):
            return SteadyState(e, np.ones(n, bool), change, _contraction(dP), it + r + 1, method)
    return SteadyState(e, change < tol, change, _contraction(dP), it + repetitions, method)


#: the step of the differences that give a paired branch's one-cycle derivative [-] (in ln xi)
PAIRED_STEP = 1e-7


def _paired_map(branches, ramps, e, steps):
    """The one-cycle map of branches with two coupled viscous stretches and its derivative by forward
    differences: one batch of three (e, e plus a step in every first stretch, in every second; each branch
    depends on its own pair alone), blocks (A11, A12, A21, A22) (n, N)."""
    per_ramp = per_ramp_branches(branches, ramps)
    n, N = e.shape[0], per_ramp[0].count
    h = PAIRED_STEP
    bump1 = np.concatenate([np.full((n, N), h), np.zeros((n, N))], axis=1)
    bump2 = bump1[:, ::-1].copy()
    three = np.concatenate([e, e + bump1, e + bump2])
    idx = np.concatenate([np.arange(n)] * 3)
    P3, _ = cycle_map(tuple(b.take(idx) for b in per_ramp), tuple(r.take(idx) for r in ramps), three, steps,
                      sensitivity=False)
    P, P1, P2 = P3[:n], P3[n:2 * n], P3[2 * n:]
    A11, A21 = (P1[:, :N] - P[:, :N]) / h, (P1[:, N:] - P[:, N:]) / h
    A12, A22 = (P2[:, :N] - P[:, :N]) / h, (P2[:, N:] - P[:, N:]) / h
    return P, (A11, A12, A21, A22)


def _paired_newton(F, blocks):
    """The Newton step (dP - I)^-1 F per branch pair."""
    A11, A12, A21, A22 = blocks
    N = F.shape[1] // 2
    m11, m12, m21, m22 = A11 - 1.0, A12, A21, A22 - 1.0
    det = m11 * m22 - m12 * m21
    F1, F2 = F[:, :N], F[:, N:]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.concatenate([(m22 * F1 - m12 * F2) / det, (m11 * F2 - m21 * F1) / det], axis=1)


def _contraction(dP):
    """The map's contraction per cycle, per component: its derivative, or for coupled pairs the larger
    eigenvalue modulus of each pair's block (both components)."""
    if not isinstance(dP, tuple):
        return dP
    A11, A12, A21, A22 = dP
    half_tr = 0.5 * (A11 + A22)
    root = np.sqrt((half_tr**2 - (A11 * A22 - A12 * A21)).astype(complex))
    rho = np.maximum(np.abs(half_tr + root), np.abs(half_tr - root))
    return np.concatenate([rho, rho], axis=1)


def cycles_to_steady_state(e_start, steady: SteadyState, tol: float = STEADY_REPORT_TOL):
    """Cycles a film started at ``e_start`` takes to come within ``tol`` (relative, in every viscous
    stretch) of the steady state, estimated from the map's contraction there (n,)."""
    gap = np.abs(np.asarray(e_start, float) - steady.e)
    if gap.shape[1] == 0:
        return np.zeros(gap.shape[0])
    rho = np.clip(np.abs(steady.contraction), 1e-300, 1.0 - 1e-16)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(gap > tol, np.log(tol / np.where(gap > 0, gap, 1.0)) / np.log(rho), 0.0)
    return np.ceil(np.max(np.maximum(k, 0.0), axis=1))


# --- the legs in time --------------------------------------------------------------------


@dataclass
class Series:
    """A leg sampled in time, per design: each array (steps + 1, n), uniform in each design's time."""

    t: np.ndarray
    lam: np.ndarray
    D: np.ndarray
    branch_stress: np.ndarray
    e_end: np.ndarray
    #: the branches' stress along 2 (the same as along 1 equal-biaxially) [Pa]
    transverse_branch_stress: np.ndarray = None
    #: the viscous stretches at the step ends, ln xi (steps + 1, n, branches components)
    e_ends: np.ndarray = None

    def take(self, idx) -> "Series":
        """The series of designs idx (an index array)."""
        return Series(self.t[:, idx], self.lam[:, idx], self.D[:, idx], self.branch_stress[:, idx], self.e_end[idx],
                      None if self.transverse_branch_stress is None else self.transverse_branch_stress[:, idx],
                      None if self.e_ends is None else self.e_ends[:, idx])


def _resample(series: np.ndarray, points: int, idx):
    """Rows of a series at ``points`` nodes spread evenly over it: computed states themselves (no
    interpolation between them, so a state on a limit curve stays on it); nodes repeat when more points
    are asked than the series has."""
    x = series if idx is None else series[:, np.atleast_1d(idx)]
    rows = np.rint(np.linspace(0.0, x.shape[0] - 1.0, points)).astype(int)
    return x[rows]


def _series_leg(name, membrane: Membrane, series: Series, mech_J, elec_J, guarantees=frozenset(),
                ends_with_discharge=False, charge_held=False) -> Leg:
    lam_b = series.lam[-1]

    def path(points, idx):
        if ends_with_discharge:
            lam, D = _resample(series.lam, points - 1, idx), _resample(series.D, points - 1, idx)
            end = lam_b if idx is None else lam_b[np.atleast_1d(idx)]
            return np.vstack([lam, end]), np.vstack([D, np.zeros(end.size)])
        return _resample(series.lam, points, idx), _resample(series.D, points, idx)

    def sampled(values):
        def offset(points, idx):
            s = _resample(values, points - 1 if ends_with_discharge else points, idx)
            return np.vstack([s, s[-1:]]) if ends_with_discharge else s

        return offset

    D_end = np.zeros_like(lam_b) if ends_with_discharge else series.D[-1]
    transverse = series.transverse_branch_stress
    return Leg(name, series.lam[0], series.D[0], lam_b, D_end, mech_J, elec_J, path, guarantees,
               ends_with_discharge, sampled(series.branch_stress),
               None if transverse is None else sampled(transverse), charge_held)


@dataclass
class LegEnergies:
    """Per volume [J/m^3], per design: work done on the film and energy dissipated along a leg."""

    mechanical: np.ndarray
    electrical: np.ndarray
    viscous: np.ndarray
    leakage: np.ndarray


def _power(membrane, branches, leakage, lam, lam_dot, e, D, values=None):
    """The integrands of a leg per volume [W/m^3]: mechanical power 2 s lam_dot, viscous and leakage
    dissipation, and 2 D^2 lam_dot / (eps lam^5) (with d(D^2 / (2 eps lam^4)), the electrical power of a
    circuit that sets D). values: the branches' ``state_values`` at (lam, e), when already known."""
    eps = membrane.permittivity_F_per_m
    s_br, s2_br, v = branches.state_values(lam, e) if values is None else values
    if branches.paired:  # any loading mode: the work conjugate along it, dF/dlambda1
        a, da, _ = membrane.loading.areal(lam)
        lk = leakage.dissipation_rate(D / (eps * a)) if leakage is not None else 0.0 * lam
        g = membrane.work_stress(lam, D) + branches.work_of(lam, s_br, s2_br)
        return g * lam_dot, v, lk, D**2 * da / (eps * a**3) * lam_dot
    s = membrane.material.stress(lam) + s_br - D**2 / (eps * lam**5)
    lk = leakage.dissipation_rate(D / (eps * lam**2)) if leakage is not None else 0.0 * lam
    return 2.0 * s * lam_dot, v, lk, 2.0 * D**2 / (eps * lam**5) * lam_dot


@dataclass
class _Grid:
    """A leg's time grid, per design: the stage times, stretches and rates (steps, stages, n), the step
    size (n,), and the step ends' times and stretches (steps + 1, n; the last time is t1 itself)."""

    t: np.ndarray
    lam: np.ndarray
    lam_dot: np.ndarray
    dt: np.ndarray
    end_t: np.ndarray
    end_lam: np.ndarray


def _grid(ramp: Ramp, t0, t1, steps: int) -> _Grid:
    n = np.size(ramp.start_s)
    t0 = per_design(t0, n)
    dt = (t1 - t0) / steps
    T = stage_times(t0, dt, steps)
    lam, lam_dot = ramp.at(T)
    starts = t0 + np.arange(steps)[:, None] * dt
    end_t = np.concatenate([t0[None], starts + dt])  # as the stepper reaches them
    end_lam = ramp.stretch(end_t)
    end_t[-1] = t1  # not t0 + steps * dt, which may round past it
    return _Grid(T, lam, lam_dot, dt, end_t, end_lam)


def _per_step(dt, values):
    """Each step's integral of a quantity given at its stages (..., steps, stages, n), with the method's
    weights (order 4) [per step, (..., steps, n)]."""
    acc = B[0] * values[..., 0, :]
    for i in range(1, len(B)):
        acc = acc + B[i] * values[..., i, :]
    return dt * acc


def _per_step_of(dt, values):
    """:func:`_per_step` of several quantities at once, each given at the stages of the steps (each broadcasting
    to (steps, stages, n)): (quantities, steps, n)."""
    return _per_step(dt, np.stack(np.broadcast_arrays(*values)))


def _integrals(dt, values):
    """The leg's integrals of the quantities given at the stages of its steps: (quantities, n)."""
    return _per_step_of(dt, values).sum(axis=1)


def run_held(membrane: Membrane, branches: Branches, leakage: Leakage | None, ramp: Ramp, e0, D0, t0, t1,
             steps: int):
    """A leg in open circuit from t0 to t1 (per design): the stretch by ``ramp``, the charge moved by
    leakage alone (fixed without it). Returns (Series, LegEnergies per volume)."""
    n = np.size(t0)
    eps = per_design(membrane.permittivity_F_per_m, n)
    g = _grid(ramp, t0, t1, steps)
    D0 = per_design(D0, n)
    if compiled_engine() and not branches.paired:  # the leg and its integrals in one call
        e_ends, D_ends, s_end, (mech, visc, leak) = held_compiled(
            branches, leakage, g.lam, g.lam_dot, membrane.material.stress(g.lam), g.dt, e0, D0, eps, membrane.loading,
            g.end_lam)
        return (Series(g.end_t, g.end_lam, D_ends, s_end, e_ends[-1], s_end, e_ends),
                LegEnergies(mech, np.zeros(n), visc, leak))
    tr = step_leg(branches, ramp, g.end_t[0], g.dt, steps, e0, leakage, D0, eps, membrane.loading, values=True,
                  stage_stretch=g.lam)
    D_stages = D0 if tr.D is None else tr.D
    D_ends = np.broadcast_to(D0, g.end_lam.shape).copy() if tr.D_ends is None else tr.D_ends
    mech, visc, leak = _integrals(g.dt, _power(membrane, branches, leakage, g.lam, g.lam_dot, tr.e, D_stages,
                                               tr.values)[:3])
    s_br, s2_br = branch_stresses(branches, g.end_lam, tr.e_ends)
    series = Series(g.end_t, g.end_lam, D_ends, s_br, tr.e_ends[-1], s2_br, tr.e_ends)
    return series, LegEnergies(mech, np.zeros(n), visc, leak)


#: the limit curves of the edge: the whole table of ``limits.CHARGE_LIMITS`` (CURVE_NAMES, then instability)
EDGE_CURVES = len(limits.CHARGE_LIMITS)


def curves_sq(membrane: Membrane, bounds, lam, branch_stress, force=None, transverse_stress=None):
    """The charge limits as D^2 [C^2/m^4] with the branches' stress (the rows of ``limits.curves_sq``: the
    branches' stress adds to the film's, as if s_min were lowered by it; the instability of the
    equilibrium spring where ``force`` (force control; inf elsewhere: as the elastic edge has it)."""
    return limits.curves_sq(membrane, bounds, lam, force, rows=EDGE_CURVES, tension_offset_Pa=branch_stress,
                            transverse_offset_Pa=transverse_stress)


def _slack(membrane, branches, bounds, lam, e, D):
    """The open circuit's least slack min_k (D_k^2 / D^2) - 1 and the curve giving it (D > 0)."""
    s_br, s2_br = branch_stresses(branches, lam, e)
    c = limits.curves_sq(membrane, bounds, lam, tension_offset_Pa=s_br,  # the events of an open circuit
                         transverse_offset_Pa=s2_br)
    k, low = np.argmin(c, axis=0), np.min(c, axis=0)  # (the lowest value itself: no gather of it)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a charge near zero: no limit near
        return np.where(D > 0, low / np.where(D > 0, D, 1.0) ** 2 - 1.0, np.inf), k


#: a step's Chebyshev series (:func:`step_series`): its nodes, and the tail (the last two terms over the largest)
#: below which it has converged; a design whose series has not is searched the numpy engine's way
SERIES_NODES = 16
SERIES_TAIL = 1e-14
#: the nodes of a series over a whole ramp (an open circuit's and the edge's: :func:`ramp_series`), the fewest
#: that converge for every design of a batch: 32 do for the example and designs near it, 64 for random designs of
#: its film over wide ranges (lambda_m 2 to 9, lambda_min 1.05 to 3, 0.01 to 50 Hz, every stretch fraction)
RAMP_SERIES_NODES = (32, 64)


@functools.lru_cache(maxsize=None)
def chebyshev_nodes(nodes: int):
    """The nodes u in [0, 1] of a series of ``nodes`` terms (first kind), and the matrix from values there to its
    coefficients (shared by every caller: not to be written into)."""
    theta = np.pi * (np.arange(nodes) + 0.5) / nodes
    to_coefficients = (2.0 / nodes) * np.cos(np.arange(nodes)[:, None] * theta[None, :])
    to_coefficients[0] *= 0.5
    return 0.5 * (1.0 + np.cos(theta)), to_coefficients


@dataclass(frozen=True)
class StepSeries:
    """A step of each design (time t + u dt, u in [0, 1]) as Chebyshev series in u, what the compiled engine's root
    searches inside it read (:func:`core.stepping.roots_in_steps`): the stretch, ln lambda1 and ln lambda2, the
    areal stretch, and each limit curve's D^2 as c0 + c1 s1 + c2 s2 in the branches' stresses s1, s2 along 1 and 2
    (``limits.curves_sq_offset_slopes``). Coefficients (nodes, n), the curves' (rows, nodes, n); ``absent``
    (rows, n): a curve that does not count (inf) on the step; ``ok`` (n,): every series converged; ``form``
    (rows, n): each curve's code for the kernels (compiled.ABSENT, READS_1, READS_2: which stresses it reads)."""

    lam: np.ndarray
    log1: np.ndarray
    log2: np.ndarray
    areal: np.ndarray
    c0: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    absent: np.ndarray
    ok: np.ndarray
    form: np.ndarray
    #: with ``quadratures``: the stretch rate, the film's work stress W' at no charge, the factor a' / (eps a^3)
    #: of D^2 in the work and in the circuit's flow, and lambda2' (rate._power's parts along the step)
    quadratures: tuple = None
    #: what ``ok`` is made of: the stretch's series converged (n,), each curve's (rows, n)
    stretch_ok: np.ndarray = None
    row_ok: np.ndarray = None

    def take(self, idx) -> "StepSeries":
        def pick(x):
            return np.ascontiguousarray(x[..., idx])

        return StepSeries(*(pick(x) for x in (self.lam, self.log1, self.log2, self.areal, self.c0, self.c1, self.c2,
                                              self.absent)),
                          self.ok[idx], pick(self.form),
                          None if self.quadratures is None else tuple(pick(x) for x in self.quadratures),
                          None if self.stretch_ok is None else self.stretch_ok[idx],
                          None if self.row_ok is None else self.row_ok[:, idx])

    def first_rows(self, rows: int) -> "StepSeries":
        """The series with the first ``rows`` limit curves alone, without quadratures: converged where those have."""
        if rows == self.c0.shape[0] and self.quadratures is None:
            return self
        ok = self.stretch_ok & self.row_ok[:rows].all(axis=0)
        return StepSeries(self.lam, self.log1, self.log2, self.areal, self.c0[:rows], self.c1[:rows], self.c2[:rows],
                          self.absent[:rows], ok, self.form[:rows], None, self.stretch_ok, self.row_ok[:rows])

    def kernel_arrays(self) -> tuple:
        return self.lam, self.log1, self.log2, self.areal, self.c0, self.c1, self.c2, self.form


def step_series(membrane: Membrane, branches, bounds, ramp: Ramp, t, dt, rows: int, force=None,
                quadratures: bool = False, nodes: int = SERIES_NODES) -> StepSeries | None:
    """The steps from t over dt (per design) as :class:`StepSeries`, the limit curves the first ``rows`` of
    ``limits.curves_sq`` (force: per design, under force control), with ``quadratures`` what rate._power reads;
    None where lambda2 is free."""
    u, to_coefficients = chebyshev_nodes(nodes)
    t_nodes = t + u[:, None] * dt
    lam, lam_dot = ramp.at(t_nodes)
    slopes = limits.curves_sq_offset_slopes(membrane, lam, rows)
    if slopes is None:
        return None
    log1, log2 = branches.drive_logs(lam) if branches.paired else (np.log(lam), np.zeros_like(lam))
    c0 = limits.curves_sq(membrane, bounds, lam, force, rows=rows)
    absent = (c0 == np.inf).all(axis=1)  # (the methods: no numpy wrappers)
    c0 = np.where(absent[:, None], 0.0, c0)
    extra = []
    if quadratures:
        L = membrane.loading
        a, da, _ = L.areal(lam)
        extra = [lam_dot * np.ones_like(lam), L.work_stress(membrane.material, lam),
                 da / (membrane.permittivity_F_per_m * a**3), L.transverse(lam)[1] * np.ones_like(lam)]
    with np.errstate(invalid="ignore", over="ignore"):
        values = np.concatenate([np.stack([lam, log1, log2, membrane.loading.areal_stretch(lam)] + extra), c0,
                                 *slopes])
        coef = series_coefficients(to_coefficients, values)
        size = np.max(np.abs(coef), axis=1)
        tail = np.max(np.abs(coef[:, -2:]), axis=1)
        ok = np.isfinite(coef).all(axis=1) & (tail <= SERIES_TAIL * size)
    R, c = rows, 4 + len(extra)
    stretch_ok, row_ok = ok[:4].all(axis=0), ok[c:c + R] & ok[c + R:c + 2 * R] & ok[c + 2 * R:]
    ok = ok.all(axis=0)
    q = [np.ascontiguousarray(x) for x in coef[:4 + len(extra)]]
    # (the codes of compiled.ABSENT, READS_1 and READS_2, which that module is not imported for)
    form = (absent.astype(np.int64) + 2 * (slopes[0] != 0).any(axis=1) + 4 * (slopes[1] != 0).any(axis=1))
    return StepSeries(*q[:4], np.ascontiguousarray(coef[c:c + R]), np.ascontiguousarray(coef[c + R:c + 2 * R]),
                      np.ascontiguousarray(coef[c + 2 * R:]), absent, ok, form, tuple(q[4:]) if extra else None,
                      stretch_ok, row_ok)


def ramp_series(membrane: Membrane, branches, bounds, ramp: Ramp, rows: int, force=None,
                quadratures: bool = False) -> StepSeries | None:
    """A ramp's :func:`step_series` over its whole duration: of the fewest RAMP_SERIES_NODES that converge for every
    design (the last tried where none do)."""
    n = np.size(ramp.start_s)
    t, d = per_design(ramp.start_s, n), per_design(ramp.duration_s, n)
    series = None
    for nodes in RAMP_SERIES_NODES:
        series = step_series(membrane, branches, bounds, ramp, t, d, rows, force, quadratures, nodes)
        if series is None or series.ok.all():
            break
    return series


class RampSeries:
    """A ramp's :class:`StepSeries` over its whole duration, for the compiled engine's legs of one film on it (an open
    circuit and the edge after it read the same): the edge's levels (EDGE_CURVES, without force control) and its
    integrands (:func:`ramp_series`), found when first asked for; the open circuit reads its own rows of them
    (:meth:`StepSeries.first_rows`). None where lambda2 is free in the stability (force control then changes the
    curves) or free."""

    def __init__(self, membrane: Membrane, branches, bounds, ramp: Ramp):
        self.membrane, self.branches, self.bounds, self.ramp = membrane, branches, bounds, ramp

    def of(self, membrane: Membrane, branches, bounds, ramp: Ramp) -> StepSeries | None:
        """The series, where they are those of this film, branches, bounds and ramp (None otherwise)."""
        if not (membrane is self.membrane and branches is self.branches and bounds is self.bounds
                and ramp is self.ramp) or membrane.loading.free_in_stability:
            return None
        if "_series" not in self.__dict__:
            self._series = ramp_series(membrane, branches, bounds, ramp, EDGE_CURVES, quadratures=True)
        return self._series


def _event_roots(membrane, branches, leakage, bounds, ramp, t, dt, e0, D0, fa, fb, idx):
    """The compiled engine's open-circuit events inside the steps from t over dt (every design's, (n,)) of the
    designs idx, their slack fa and fb at the steps' ends, from the viscous stretches e0 and the charge D0 at the
    steps' starts: (found, the fractions of the steps, the events), found False where a step's series has not
    converged (the caller searches those the numpy way). The series are found for the whole batch: no part of the
    film is taken for them."""
    found, theta, k = np.zeros(idx.size, bool), np.full(idx.size, np.nan), np.zeros(idx.size, np.int64)
    series = step_series(membrane, branches, bounds, ramp, t, dt, limits.OPEN_CIRCUIT_EVENTS)
    if series is None:
        return found, theta, k
    found = series.ok[idx]
    J = idx[found]
    if J.size:
        every = J.size == np.size(t)
        eps = membrane.permittivity_F_per_m * np.ones(np.size(t))
        theta[found], k[found] = roots_in_steps(
            series if every else series.take(J), dt[J], fa[found], fb[found], 1e-12, e0[J],
            branches if every else branches.take(J), leakage if leakage is None or every else leakage.take(J), eps[J],
            D0[J])
    return found, theta, k


@dataclass
class OpenCircuitEnd:
    """Where a held relaxation meets the first limit: time [s], event code (index into CURVE_NAMES,
    -1: none before the end), whether the start was already beyond one."""

    t: np.ndarray
    event: np.ndarray
    started_outside: np.ndarray


def find_open_circuit_end(membrane, branches, leakage, bounds, ramp: Ramp, e0, D0, steps: int,
                          tol: float = limits.BOUNDARY_RTOL, shared: RampSeries | None = None) -> OpenCircuitEnd:
    """March the open-circuit relaxation over the ramp and find, per design, the first time a limit is
    reached (tension with the branches' stress, breakdown, output voltage): bracketed by the steps,
    refined by root finding on a partial step from the bracket's start. shared: the ramp's series the
    compiled engine reads, when the caller shares them with a later leg (:class:`RampSeries`)."""
    n = np.size(ramp.start_s)
    eps = per_design(membrane.permittivity_F_per_m, n)
    t0, t1 = per_design(ramp.start_s, n), ramp.start_s + ramp.duration_s
    dt = (t1 - t0) / steps
    D0 = per_design(D0, n)
    if compiled_engine():  # in one compiled call, where the ramp's series converge for every design
        series = None if shared is None else shared.of(membrane, branches, bounds, ramp)
        if series is not None:  # (where its rows have not converged, no fewer nodes of them would)
            series = series.first_rows(limits.OPEN_CIRCUIT_EVENTS)
        else:
            series = ramp_series(membrane, branches, bounds, ramp, limits.OPEN_CIRCUIT_EVENTS)
        if series is not None and series.ok.all():
            first, theta, event, started = open_circuit_end_compiled(
                series, ramp.duration_s, ramp_at_stages(ramp, t0, dt, steps, n), dt, tol, e0, D0, branches, leakage,
                eps, membrane.loading)
            t_end = np.where(started, t0, t1)
            at = np.flatnonzero(first >= 0)
            t_end[at] = (t0[at] + first[at] * dt[at]) + theta[at] * dt[at]
            return OpenCircuitEnd(t_end, event, started)
    tr = step_leg(branches, ramp, t0, dt, steps, e0, leakage, D0, eps, membrane.loading, stages=False)
    D = np.broadcast_to(D0, (steps + 1, n)) if tr.D_ends is None else tr.D_ends
    t_ends = np.concatenate([t0[None], t0 + np.arange(steps)[:, None] * dt + dt])
    g, k = _slack(membrane, branches, bounds, ramp.stretch(t_ends), tr.e_ends, D)
    started = g[0] < -tol
    t_end = np.where(started, t0, t1)
    event = np.where(started, k[0], -1)
    below = g[1:] < 0.0
    crossed = below.any(axis=0) & ~started
    first = first_true(below)  # the step that brackets the first crossing
    cols = np.arange(n)
    e_at, D_at, t_at = tr.e_ends[first, cols], D[first, cols], t0 + first * dt
    idx = np.flatnonzero(crossed)
    if idx.size:
        taken = {}

        def parts(J):  # the batch's parts for designs J, taken once per set of designs
            key = J.tobytes()
            if key not in taken:
                everyone = J.size == n and bool(np.all(J == cols))
                taken[key] = ((membrane, branches, ramp, leakage, bounds) if everyone else
                              (membrane.take(J), branches.take(J), ramp.take(J),
                               None if leakage is None else leakage.take(J), bounds.take(J)))
            return taken[key]

        def partial_step(theta, J):  # the state a fraction theta into the bracketing step
            m, b, r, lk, bd = parts(J)
            h = theta * dt[J]
            one = step_leg(b, r, t_at[J], h, 1, e_at[J], lk, D_at[J], eps[J], m.loading, stages=False)
            DD = D_at[J] if one.D_ends is None else one.D_ends[-1]
            return _slack(m, b, bd, r.stretch(t_at[J] + h), one.e_ends[-1], DD)

        # the march's slack at the bracket's ends: the ends of the partial step at theta = 0 and 1
        if compiled_engine():  # in one compiled call, where the bracketing steps' series converge
            found, theta, k = _event_roots(membrane, branches, leakage, bounds, ramp, t_at, dt, e_at, D_at,
                                           g[first[idx], idx], g[first[idx] + 1, idx], idx)
            t_end[idx[found]] = t_at[idx[found]] + theta[found] * dt[idx[found]]
            event[idx[found]] = k[found]
            idx = idx[~found]
    if idx.size:
        theta = find_root(lambda x, j: partial_step(x, idx[j])[0], np.zeros(idx.size), np.ones(idx.size),
                          fa=g[first[idx], idx], fb=g[first[idx] + 1, idx], xtol=1e-12)
        t_end[idx] = t_at[idx] + theta * dt[idx]
        event[idx] = partial_step(theta, idx)[1]
    return OpenCircuitEnd(t_end, event, started)


#: how far below the level the edge is on another must be to take over from it, relative [-]
TIE_RTOL = 1e-12


class _Edge:
    """The edge of the allowable region as a relaxation follows it: D^2 = max(0, min(cap, limit curves)),
    ``cap`` the charge held so far (the circuit never puts charge back). Modes: 0 held at the cap, 1..EDGE_CURVES
    on the curves of ``limits.CHARGE_LIMITS`` in order (instability under force control only), ``EMPTY`` no
    charge left."""

    EMPTY = EDGE_CURVES + 1

    def __init__(self, membrane, branches, leakage, bounds, ramp, force=None, shared: RampSeries | None = None):
        self.membrane, self.branches, self.leakage, self.bounds, self.ramp = membrane, branches, leakage, bounds, ramp
        n = np.size(ramp.start_s)
        self.force = np.zeros(n, bool) if force is None else np.broadcast_to(np.asarray(force, bool), (n,))
        self.eps = per_design(membrane.permittivity_F_per_m, n)
        self.shared = shared

    def take(self, J) -> "_Edge":
        """The edge of designs J (taken once per set: a root search asks for the same sets again)."""
        J = np.asarray(J)
        if J.ndim == 1 and J.dtype.kind in "iu" and J.size == self.force.size and bool(np.all(J == np.arange(J.size))):
            return self  # every design, in order: the edge itself
        key = J.tobytes()
        taken = self.__dict__.setdefault("_taken", {})
        if key not in taken:
            taken[key] = _Edge(self.membrane.take(J), self.branches.take(J),
                               None if self.leakage is None else self.leakage.take(J), self.bounds.take(J),
                               self.ramp.take(J), self.force[J])
        return taken[key]

    def corner_steps(self, J, t, e, dt, cap_sq, mode0, mode1, corners: int = 3):
        """:meth:`split_step` of the steps from t over dt of designs J (a design's several steps among them). The
        compiled engine reads them from the ramp's series (:meth:`relaxation_series`) where they converge for every design
        of J, without the edge of those designs apart; else from their own."""
        if compiled_engine():
            series, n = self.relaxation_series(), self.eps.size
            duration = per_design(self.ramp.duration_s, n)[J]
            if series is not None and series.ok[J].all() and (duration > 0).all():
                origin = (t - per_design(self.ramp.start_s, n)[J]) / duration
                return split_steps_compiled(series.take(J), duration, e, cap_sq, mode0, mode1, corners,
                                            self.branches.take(J),
                                            None if self.leakage is None else self.leakage.take(J), self.eps[J],
                                            TIE_RTOL, origin, dt / duration)
        return self.take(J).split_step(t, e, dt, cap_sq, mode0, mode1, corners)

    def relaxation_series(self):
        """The whole ramp's :class:`StepSeries` (its levels and integrands: :func:`ramp_series`; None where lambda2 is
        free), found once: the ones shared with the legs before it where they are this edge's."""
        if "_ramp_series" not in self.__dict__:
            shared = None if self.shared is None or self.force.any() else (  # (the shared have no force control)
                self.shared.of(self.membrane, self.branches, self.bounds, self.ramp))
            self._ramp_series = shared if shared is not None else ramp_series(
                self.membrane, self.branches, self.bounds, self.ramp, EDGE_CURVES, self.force, quadratures=True)
        return self._ramp_series

    def levels(self, t, e, cap_sq):
        """(stretch, rate, branch stress, the candidates for D^2 (the cap, then the EDGE_CURVES curves) stacked)."""
        lam, lam_dot = self.ramp.at(t)
        s_br, s2_br = branch_stresses(self.branches, lam, e)
        c = curves_sq(self.membrane, self.bounds, lam, s_br, self.force, s2_br)
        return lam, lam_dot, s_br, np.concatenate([np.broadcast_to(cap_sq, lam.shape)[None], c])

    def mode(self, t, e, cap_sq):
        v = self.levels(t, e, cap_sq)[3]
        return self.mode_of(v), v

    @classmethod
    def mode_of(cls, v):
        """The active level of the stacked candidates v (the cap first): the lowest, EMPTY where it is <= 0."""
        # a cap equal to the curve it was taken from (every step's start) is on the curve, not held
        tied = v.copy()
        tied[0] = v[0] * (1.0 + TIE_RTOL) + 1e-300
        k = np.argmin(tied, axis=0)
        at = v.reshape(v.shape[0], -1)[k.ravel(), np.arange(k.size)].reshape(k.shape)  # (no take_along_axis: dearer)
        return np.where(at <= 0.0, cls.EMPTY, k)

    def displacement(self, t, e, cap_sq):
        lam, lam_dot, s_br, v = self.levels(t, e, cap_sq)
        return lam, lam_dot, s_br, np.sqrt(np.maximum(np.min(v, axis=0), 0.0))

    def rates(self, t, e, cap_sq):
        """The leg's integrands per volume (:func:`_power`) on the edge."""
        lam, lam_dot, _, D = self.displacement(t, e, cap_sq)
        return _power(self.membrane, self.branches, self.leakage, lam, lam_dot, e, D)

    def step(self, t, e, dt, cap_sq):
        """One step of the viscous stretches from e, and its integrals on the edge under the cap."""
        tr = step_leg(self.branches, self.ramp, t, dt, 1, e)
        values = self.rates(stage_times(t, dt, 1)[0], tr.e[0], cap_sq)
        return tr.e_ends[-1], tuple(_per_step(dt, x[None])[0] for x in values)

    @classmethod
    def _leave(cls, v, mode):
        """How far the edge is from leaving ``mode`` (positive while it holds, zero where it leaves): the gap
        to the nearest other level, or to zero charge; for no charge (EMPTY), how far the levels are below 0."""
        cols = np.arange(v.shape[1])
        lowest = np.min(v, axis=0)
        on = v[np.minimum(mode, EDGE_CURVES), cols]
        # a level tied with the one the edge is on does not take over from it, so rounding makes no corner: the
        # cap ties with the curve it was taken from, a curve with the one the edge has just left for it
        with np.errstate(invalid="ignore"):
            others = np.where(np.isinf(v), v, v + TIE_RTOL * np.abs(v) + 1e-300)
        others[0] = v[0] * (1.0 + TIE_RTOL) + 1e-300
        others[np.minimum(mode, EDGE_CURVES), cols] = np.inf
        return np.where(mode == cls.EMPTY, -lowest, np.minimum(np.min(others, axis=0) - on, on))

    def split_step(self, t, e, dt, cap_sq, mode0, mode1, corners: int = 3):
        """A step with corners of the edge inside (the active level changes): each corner found (a root of
        :meth:`_leave`), the step taken piece by piece, so the quadratures keep their order. Returns (e,
        quadratures, cap). The compiled engine takes every step in one call (compiled.split_steps), reading the
        levels and integrands inside the steps from their series (:func:`step_series`), where every design's has
        converged."""
        if compiled_engine():
            series = step_series(self.membrane, self.branches, self.bounds, self.ramp, t, dt, EDGE_CURVES, self.force,
                                 quadratures=True)
            if series is not None and series.ok.all():  # every piece and its integrals in one call
                return split_steps_compiled(series, dt, e, cap_sq, mode0, mode1, corners, self.branches, self.leakage,
                                            self.eps, TIE_RTOL)
        n = e.shape[0]
        done = np.zeros(n)  # fraction of the step taken
        mode, cap = mode0.copy(), cap_sq.copy()
        total = None
        for _ in range(corners + 1):
            start, rest = t + done * dt, (1.0 - done) * dt

            def levels(x, j, e_end=None):  # at the end of the piece's fraction x (e_end: the viscous stretches there)
                sub = self if j.size == n else self.take(j)
                if e_end is None:
                    e_end = e[j] if np.ndim(x) == 0 and x == 0 else step_leg(
                        sub.branches, sub.ramp, start[j], x * rest[j], 1, e[j], stages=False).e_ends[-1]
                return sub.mode(start[j] + x * rest[j], e_end, cap[j])[1]

            g1 = self._leave(levels(np.ones(n), np.arange(n)), mode)
            turn = (mode != mode1) & (g1 < 0) & (rest > 0)
            frac = np.ones(n)
            if turn.any():
                sel = np.flatnonzero(turn)
                g0 = self._leave(levels(0.0, sel), mode[sel])  # the piece's start: no step
                frac[sel] = 0.0  # (left at its start already: the corner is there, nothing to search)
                held = g0 > 0
                if held.any():
                    at = sel[held]
                    # (past the crossing: the edge has left its mode where the next piece starts, which the
                    # level it meets, within the tie allowance of the one it left, then holds)
                    frac[at] = find_root(lambda x, j: self._leave(levels(x, at[j]), mode[at[j]]), np.zeros(at.size),
                                         np.ones(at.size), fa=g0[held], fb=g1[at], xtol=1e-10, past=True)
            e, q = self.step(start, e, frac * rest, cap)
            total = q if total is None else tuple(a + b for a, b in zip(total, q))
            v = levels(frac, np.arange(n), e)
            cap = np.minimum(cap, np.maximum(np.min(v, axis=0), 0.0))
            # the mode after a corner: the level it met, or no charge
            cols = np.arange(n)
            others = v.copy()
            on = np.minimum(mode, EDGE_CURVES)
            others[on, cols] = np.inf
            met = np.argmin(others, axis=0)
            hit_zero = (mode != self.EMPTY) & (np.abs(v[on, cols]) <= np.abs(others[met, cols] - v[on, cols]))
            new = np.where(mode == self.EMPTY, np.argmin(v, axis=0), np.where(hit_zero, self.EMPTY, met))
            mode = np.where(turn, new, mode)
            done = done + frac * (1.0 - done)
            if np.all(done >= 1.0):
                break
        if np.any(done < 1.0):  # more corners than pieces: the rest in one piece
            rest = (1.0 - done) * dt
            e, q = self.step(t + done * dt, e, rest, cap)
            total = tuple(a + b for a, b in zip(total, q))
        return e, total, cap


#: passes at most over a leg along the edge to settle its caps and corners (a corner can lower the cap of
#: every later step: the lowest level inside its step; one pass finds them, the next confirms, and a
#: lowered cap can make a new corner or two)
EDGE_PASSES = 8


def run_along_edge(membrane: Membrane, branches: Branches, leakage: Leakage | None, bounds, ramp: Ramp, e0, D0,
                   t0, t1, steps: int, force=None, shared: RampSeries | None = None):
    """A leg from t0 to t1 on which the circuit draws charge off as the edge of the allowable region
    requires (D never above the lowest limit curve, never put back), ending with the discharge of what
    is left. Leakage through the film is made up by the circuit. A step with a corner of the edge in it
    (the active curve changes) has its integrals taken piece by piece, split at the corner. ``force``: per
    design, under force control (the instability curve counts). Returns (Series, LegEnergies per volume);
    the electrical work includes the final discharge. shared: the ramp's series the compiled engine reads,
    when the caller shares them with the legs before (:class:`RampSeries`).

    The viscous stretches do not depend on the charge, so they are stepped first over the whole leg; the
    charge at each step's end is then the lowest level met so far (the cap: the charge held at the step's
    start, the limit curves at its end, and the lowest level inside a step with corners)."""
    n = np.size(t0)
    edge = _Edge(membrane, branches, leakage, bounds, ramp, force, shared)
    eps = edge.eps
    g = _grid(ramp, t0, t1, steps)
    compiled = compiled_engine() and not branches.paired  # (the leg, its stresses and its integrals compiled)
    if compiled:
        e_ends, values, s_end, SB = march_compiled(branches, g.lam, g.dt, e0, g.end_lam)
        s2_end = s_end
    else:
        tr = step_leg(branches, ramp, g.end_t[0], g.dt, steps, e0, values=True, stage_stretch=g.lam)
        e_ends, values = tr.e_ends, tr.values
        s_end, s2_end = branch_stresses(branches, g.end_lam, e_ends)
    D_start = per_design(D0, n)
    s_st, s2_st, _ = values
    L = membrane.loading
    if L.free or L.free_in_stability:  # (a curve that is a root: each set of stretches searched on its own)
        c_end = curves_sq(membrane, bounds, g.end_lam, s_end, edge.force, s2_end)  # (curves, steps + 1, n)
        c_st = curves_sq(membrane, bounds, g.lam, s_st, edge.force, s2_st)
    else:  # the curves at the steps' ends and at their stages in one evaluation (the material's with them)
        def flat(ends, stages):  # (peak memory: about three more arrays of the leg's stretches while it runs)
            return np.concatenate([ends, np.broadcast_to(stages, g.lam.shape).reshape(-1, n)])

        c_all = curves_sq(membrane, bounds, flat(g.end_lam, g.lam), flat(s_end, s_st), edge.force, flat(s2_end, s2_st))
        c_end, c_st = c_all[:, :steps + 1], c_all[:, steps + 1:].reshape((c_all.shape[0],) + g.lam.shape)
    low_end = np.min(c_end, axis=0)
    # a corner step is split between the very times its two modes are read at (an ulp apart would move a
    # near-tie of the cap and a curve, 1e-12, and with it the mode the split starts in)
    starts, spans = g.end_t[:-1], g.end_t[1:] - g.end_t[:-1]
    inside = np.full((steps, n), np.inf)  # the lowest level inside a step with corners
    done = {}  # (step, design) -> (cap, modes, (q, cap after)) of the corners taken
    first = np.minimum(D_start**2, low_end[0])[None]

    def caps():  # D^2 at every step end: the lowest level met so far
        return np.maximum(running_min(np.concatenate([first, np.minimum(low_end[1:], inside)])), 0.0)

    for _ in range(EDGE_PASSES):
        cap = caps()
        mode0 = _Edge.mode_of(np.concatenate([cap[None, :-1], c_end[:, :-1]]))
        mode1 = _Edge.mode_of(np.concatenate([cap[None, :-1], c_end[:, 1:]]))
        kk, jj = np.nonzero(mode0 != mode1)
        keys = [(k, j, cap[k, j], mode0[k, j], mode1[k, j]) for k, j in zip(kk.tolist(), jj.tolist())]
        new = [i for i, key in enumerate(keys) if done.get(key[:2], (None,))[:3] != key[2:]]
        if not new and len(done) == len(keys):
            break
        if new:
            sel = np.array(new)
            K, J = kk[sel], jj[sel]
            _, q_c, cap_c = edge.corner_steps(J, starts[K, J], e_ends[K, J], spans[K, J], cap[K, J], mode0[K, J],
                                              mode1[K, J])
            for i, k, j in zip(range(sel.size), K.tolist(), J.tolist()):
                done[(k, j)] = (cap[k, j], mode0[k, j], mode1[k, j], tuple(q[i] for q in q_c), cap_c[i])
        done = {key[:2]: done[key[:2]] for key in keys}
        inside = np.full((steps, n), np.inf)
        for (k, j), entry in done.items():
            inside[k, j] = entry[4]
    else:  # out of passes: the caps from the last corners found (their lowest levels inside), as they are
        cap = caps()
    # the integrals over the steps, at the stages on the edge with each step's cap
    D_st = np.sqrt(np.maximum(np.minimum(cap[:-1, None, :], np.min(c_st, axis=0)), 0.0))
    if compiled:
        q = stage_integrals_compiled(g.lam, g.lam_dot, membrane.material.stress(g.lam), SB, values[2], D_st, g.dt,
                                     leakage, eps)
    else:
        q = _per_step_of(g.dt, _power(membrane, branches, leakage, g.lam, g.lam_dot, tr.e, D_st, tr.values))
    for (k, j), entry in done.items():
        q[:, k, j] = entry[3]
    mech, visc, leak, flow = q.sum(axis=1)
    series = Series(g.end_t, g.end_lam, np.sqrt(cap), s_end, e_ends[-1], s2_end, e_ends)
    # phi dQ = d(D^2 / (2 eps lam^4)) + 2 D^2 / (eps lam^5) dlam per volume; what is left is discharged
    a0 = membrane.areal_stretch(g.end_lam[0])
    elec = -D_start**2 / (2.0 * eps * a0 * a0) + flow + leak
    return series, LegEnergies(mech, elec, visc, leak)


def run_driven(membrane: Membrane, branches: Branches, leakage: Leakage | None, ramp: Ramp, e0, t0, t1, steps: int,
               displacement):
    """A leg from t0 to t1 on which the circuit sets the charge: ``displacement(lam) -> D`` [C/m^2] (a
    battery: D = eps lam^4 phi / L3; a constant true field: D = eps lam^2 E), making up what leaks.
    Returns (Series, LegEnergies per volume); no discharge at the end."""
    n = np.size(t0)
    eps = membrane.permittivity_F_per_m * np.ones(n)
    g = _grid(ramp, t0, t1, steps)
    tr = step_leg(branches, ramp, g.end_t[0], g.dt, steps, e0, values=True, stage_stretch=g.lam)
    q = _power(membrane, branches, leakage, g.lam, g.lam_dot, tr.e, displacement(g.lam), tr.values)
    mech, visc, leak, flow = _integrals(g.dt, q)
    D_ends = displacement(g.end_lam) * np.ones_like(g.end_lam)
    s_br, s2_br = branch_stresses(branches, g.end_lam, tr.e_ends)
    lam0, lam1 = g.end_lam[0], ramp.stretch(t1)
    D0, D1 = D_ends[0], displacement(lam1)
    a0, a1 = membrane.areal_stretch(lam0), membrane.areal_stretch(lam1)
    elec = D1**2 / (2.0 * eps * a1 * a1) - D0**2 / (2.0 * eps * a0 * a0) + flow + leak
    return Series(g.end_t, g.end_lam, D_ends, s_br, tr.e_ends[-1], s2_br, tr.e_ends), LegEnergies(mech, elec, visc, leak)


def run_stretch(membrane: Membrane, branches: Branches, ramp: Ramp, e0, steps: int):
    """The uncharged stretch over a ramp (D = 0). Returns (Series, LegEnergies per volume)."""
    n = np.size(ramp.start_s)
    return run_held(membrane, branches, None, ramp, e0, np.zeros(n), ramp.start_s,
                    ramp.start_s + ramp.duration_s, steps)


def series_leg(name, membrane, series, energies: LegEnergies, guarantees=frozenset(), ends_with_discharge=False,
               charge_held=False):
    """A :class:`~degcli.core.legs.Leg` of a leg run in time (works in J; charge_held: on open circuit)."""
    V0 = membrane.volume_m3
    return _series_leg(name, membrane, series, V0 * energies.mechanical, V0 * energies.electrical, guarantees,
                       ends_with_discharge, charge_held)


__all__ = ["Ramp", "RampSeries", "cycle_ramps", "cycle_map", "periodic_steady_state", "cycles_to_steady_state", "run_held",
           "run_along_edge", "run_driven", "run_stretch", "find_open_circuit_end", "series_leg", "curves_sq",
           "CURVE_NAMES"]
