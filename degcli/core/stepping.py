"""The time loop of a cycle in time: the branches' viscous stretches and the leaking charge stepped over a leg.

Of a film in time only two things need a loop over time steps: the viscous stretches (their flow depends
on the stretch history alone, never on the charge) and the charge of an open circuit that leaks (it
depends on the stretch and on itself). Everything else along a leg (stresses, limit curves, energies) is
algebraic in those states, so ``core.rate`` evaluates it afterwards over every step and stage at once,
with the material models of the registry. What is stepped here is material-free: the stretch is the
driver's, known at every stage time before the loop starts.

Two engines step it, with the same method and arithmetic (``core.integrate``: SDIRK4, Newton per stage):

- ``"numpy"``, the reference: the designs of a batch vectorised, a Python loop over the steps;
- ``"compiled"``: kernels compiled by numba (``core.compiled``, the ``compiled`` extra), one call per leg.

The engine is the compiled one where numba is installed, else numpy; ``DEG_ENGINE=numpy`` (or
``compiled``) in the environment, or ``core.engines.using``, chooses. The two agree to rounding (tests:
1e-10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arrays import per_design
from .engines import engine
from .integrate import C, sdirk_step
from .viscoelastic import branch_flow

def _kernels():
    """The compiled engine's kernels: built ahead of time where they can be, else numba's (``core.prebuilt``)."""
    from . import prebuilt

    return prebuilt.kernels()


# --- the systems the numpy engine steps ------------------------------------------------------


def flow_system(branches, ramp):
    """The branches' flow as an integrate.sdirk_step system: at time t, e -> (de/dt, its derivative)."""
    tau = branches.relaxation_times_s
    if branches.paired:  # two viscous stretches per branch, coupled: 2x2 blocks
        def at_paired(t):
            lam = ramp.stretch(t)
            return lambda e: branches.flow(lam, e)

        return at_paired

    def at(t):
        log_lam = np.log(ramp.stretch(t))[:, None]
        return lambda e: branch_flow(np.exp(log_lam - e), tau)

    return at


def leak_system(leakage, ramp, eps, loading):
    """The leaking charge as a system: at time t, D -> (dD/dt, its derivative); None (a constant state)
    without leakage. loading: the film's (``core.kinematics``; its areal stretch sets the true field)."""
    if leakage is None:
        return None

    def at(t):
        areal = loading.areal_stretch(ramp.stretch(t))
        return lambda D: leakage.displacement_rate(areal, D, eps)

    return at


# --- a leg's steps -------------------------------------------------------------------------


#: the method's c_i on the stage axis of (steps, stages, n)
_C_STAGES = np.asarray(C)[None, :, None]


def stage_times(t0, dt, steps: int):
    """The stage times of ``steps`` steps of size dt from t0 (per design): (steps, stages, n), each
    ``(t0 + k dt) + c_i dt`` as the stepper forms it."""
    t0, dt = np.asarray(t0, float), np.asarray(dt, float)
    starts = t0 + np.arange(steps)[:, None] * dt
    return starts[:, None, :] + _C_STAGES * dt


def ramp_at_stages(ramp, t0, dt, steps: int, n: int):
    """The ramp's stretch at the :func:`stage_times` of ``steps`` steps of dt from t0 (per design: n of them)."""
    return ramp.stretch(stage_times(per_design(t0, n), per_design(dt, n), steps))


@dataclass
class Trajectory:
    """A leg stepped: per step and stage the viscous stretches ``e`` (steps, stages, n, K) and the charge
    ``D`` (steps, stages, n; None when held without leakage), the states at the step ends (``e_ends``
    (steps + 1, n, K), ``D_ends`` (steps + 1, n), the start first), d(e at the end)/d(e at the start)
    per component when asked (n, K), and the branches' ``state_values`` at every stage when asked (their
    stress along 1 and 2 and their dissipation rate, each (steps, stages, n))."""

    e: np.ndarray
    D: np.ndarray
    e_ends: np.ndarray
    D_ends: np.ndarray
    sensitivity: np.ndarray = None
    values: tuple = None


def step_leg(branches, ramp, t0, dt, steps: int, e0, leakage=None, D0=None, eps=None, loading=None,
             sensitivity: bool = False, stages: bool = True, values: bool = False,
             stage_stretch=None) -> Trajectory:
    """Step the viscous stretches (and, with ``leakage``, the leaking charge from D0) over ``steps`` steps
    of size dt from t0 along ``ramp``. ``stages=False`` keeps the step ends alone (``e``, ``D`` None);
    ``values``: the branches' stresses and dissipation at every stage too (with the stages only);
    ``stage_stretch``: the ramp's stretch at the :func:`stage_times`, when the caller has it already."""
    if values and not stages:
        raise ValueError("step_leg: the branches' values at the stages need the stages (stages=True)")
    n = np.shape(e0)[0]

    def at_stages():
        return ramp_at_stages(ramp, t0, dt, steps, n) if stage_stretch is None else stage_stretch

    if engine() == "compiled":
        return _step_compiled(branches, at_stages(), dt, steps, e0, leakage, D0, eps, loading, sensitivity, stages,
                              values)
    tr = _step_numpy(branches, ramp, t0, dt, steps, e0, leakage, D0, eps, loading, sensitivity, stages)
    if values:
        tr.values = branches.state_values(at_stages(), tr.e)
    return tr


def _step_numpy(branches, ramp, t0, dt, steps, e0, leakage, D0, eps, loading, sensitivity, stages):
    e = np.array(e0, float)
    n, K = e.shape
    dt = np.asarray(dt, float) * np.ones(n)
    t0 = np.asarray(t0, float) * np.ones(n)
    systems, ys = [flow_system(branches, ramp) if K else None], [e]
    leaking = leakage is not None
    if leaking:
        systems.append(leak_system(leakage, ramp, eps, loading))
        ys.append(np.array(D0, float) * np.ones(n))
    sensitivity = sensitivity and K and not branches.paired
    E = np.empty((steps, len(C), n, K)) if stages else None
    Dst = np.empty((steps, len(C), n)) if stages and leaking else None
    e_ends, D_ends = np.empty((steps + 1, n, K)), np.empty((steps + 1, n)) if leaking else None
    e_ends[0] = e
    if leaking:
        D_ends[0] = ys[1]
    de = np.ones_like(e)
    for k in range(steps):
        ys, st, sens = sdirk_step(systems, ys, t0 + k * dt, dt, sensitivity)
        if sensitivity:
            de = de * sens[0]
        e_ends[k + 1] = ys[0]
        if stages:
            E[k] = np.stack(st.y[0])
        if leaking:
            D_ends[k + 1] = ys[1]
            if stages:
                Dst[k] = np.stack(st.y[1])
    return Trajectory(E, Dst, e_ends, D_ends, de if sensitivity else None)


def _step_compiled(branches, lam, dt, steps, e0, leakage, D0, eps, loading, sensitivity, stages, values):
    """The compiled engine's leg; lam: the driven stretch at the stage times (steps, stages, n)."""
    kernels = _kernels()
    n, eT, tau, G = _problems(e0, branches)  # (component-major: designs innermost, in lanes)
    K = eT.shape[0]
    dt = per_design(dt, n)
    keep = steps if stages else 0
    E = np.empty((keep, len(C), K, n))
    e_ends = np.empty((steps + 1, K, n))
    de = np.ones((K, n))
    stage_values = None
    if K and branches.paired:
        log1, log2 = branches.drive_logs(lam)
        kernels.paired_flow(np.ascontiguousarray(log1), np.ascontiguousarray(log2), tau, eT, dt, E, e_ends)
        if values:
            stage_values = branches.state_values(lam, E.transpose(0, 1, 3, 2))
    elif K:
        SB, VB = (np.empty((steps if values else 0, len(C), n)) for _ in range(2))
        kernels.flow(np.ascontiguousarray(np.log(lam)), tau, G, eT, dt, bool(sensitivity), E, e_ends, de, SB, VB)
        if values:
            s_br = SB / lam
            stage_values = (s_br, s_br, VB)
    else:
        e_ends[:] = eT
        if values:
            stage_values = branches.state_values(lam, E.transpose(0, 1, 3, 2))
    Dst = D_ends = None
    if leakage is not None:
        areal = loading.areal_stretch(lam)
        Dst = np.empty((keep, len(C), n))
        D_ends = np.empty((steps + 1, n))
        _, sigma_0, field_scale = _leaking(leakage, n)
        kernels.leak(np.ascontiguousarray(areal), sigma_0, field_scale, per_design(eps, n), per_design(D0, n), dt, Dst,
                     D_ends)
    sens = de.T if sensitivity and K and not branches.paired else None
    return Trajectory(E.transpose(0, 1, 3, 2) if stages else None, Dst if stages else None,
                      e_ends.transpose(0, 2, 1), D_ends, sens, stage_values)


# --- roots inside a step (the compiled engine) ---------------------------------------------------


def compiled_engine() -> bool:
    """Whether the compiled engine steps now (it also finds the roots inside steps: :func:`roots_in_steps`,
    :func:`split_steps_compiled`)."""
    return engine() == "compiled"


def roots_in_steps(series, dt, fa, fb, xtol: float, e0, branches, leakage, eps, D0):
    """The compiled engine's open-circuit events inside steps, one per design of ``series`` (a
    ``core.rate.StepSeries`` of the designs' steps, each dt long): the fraction x in [0, 1] of the step where the
    least slack (the charge D0 leaking where ``leakage``) is zero, bracketed by its values fa and fb at 0 and 1, to
    xtol, with the viscous stretches e0 (n, components) at the step's start. Returns (the roots, the lowest curve's
    row at each)."""
    kernels = _kernels()
    m, e, tau, G = _problems(e0, branches)
    ones = np.ones(m)
    leaking, sigma_0, field_scale = _leaking(leakage, m)
    roots, rows = np.empty(m), np.zeros(m, np.int64)
    kernels.step_roots(dt * ones, np.asarray(fa, float) * ones, np.asarray(fb, float) * ones, float(xtol), e,
                       bool(branches.paired), tau, G, leaking, sigma_0, field_scale, eps * ones, D0 * ones,
                       *series.kernel_arrays(), roots, rows)
    return roots, rows


def open_circuit_end_compiled(series, duration, lam, dt, tol: float, e0, D0, branches, leakage, eps, loading):
    """The compiled engine's end of an open circuit (``core.rate.find_open_circuit_end``'s method in one call):
    series the ramp's ``core.rate.StepSeries`` over its whole duration (n,), the march over the steps of dt (n,)
    from the viscous stretches e0 (n, components) and the charge D0, lam the driven stretch at their stage times
    (steps, stages, n). Returns (the step bracketing the first crossing, -1 for none; the fraction of that step
    where it is; the event's row; whether the start was beyond a limit by more than tol)."""
    kernels = _kernels()
    m, e, tau, G = _problems(e0, branches)
    leaking, sigma_0, field_scale = _leaking(leakage, m)
    if branches.paired:
        log1, log2 = (np.ascontiguousarray(x) for x in branches.drive_logs(lam))
    else:
        log1, log2 = np.ascontiguousarray(np.log(lam)), np.empty((0,) + lam.shape[1:])
    areal = _areal_where_leaking(leakage, loading, lam)
    first, theta, event, started = np.empty(m, np.int64), np.empty(m), np.empty(m, np.int64), np.empty(m, bool)
    kernels.open_circuit_end(log1, log2, areal, per_design(dt, m), per_design(duration, m), float(tol), e,
                             per_design(D0, m), bool(branches.paired), tau, G, leaking, sigma_0, field_scale,
                             per_design(eps, m), *series.kernel_arrays(), first, theta, event, started)
    return first, theta, event, started


def held_compiled(branches, leakage, lam, lam_dot, stress_eq, dt, e0, D0, eps, loading, end_lam):
    """The compiled engine's held leg of equal-biaxial branches (``core.rate.run_held``'s method in one call): lam,
    lam_dot and stress_eq (the film's nominal stress at no charge) at the stage times (steps, stages, n), end_lam
    at the steps' ends (steps + 1, n), the leg from the viscous stretches e0 (n, components) and the charge D0.
    Returns (the viscous stretches at the steps' ends (steps + 1, n, components), the charge there (steps + 1, n),
    the branches' stress there (steps + 1, n), the integrals per volume (mechanical, viscous, leakage))."""
    kernels = _kernels()
    n, eT, tau, G = _problems(e0, branches)
    steps = lam.shape[0]
    _, sigma_0, field_scale = _leaking(leakage, n)
    lam = np.ascontiguousarray(lam, dtype=float)
    areal = _areal_where_leaking(leakage, loading, lam)
    e_ends, D_ends = np.empty((steps + 1, eT.shape[0], n)), np.empty((steps + 1, n))
    s_end, q = np.empty((steps + 1, n)), np.empty((3, n))
    end_lam = np.ascontiguousarray(end_lam, dtype=float)
    kernels.held(np.log(lam), lam, np.ascontiguousarray(lam_dot, dtype=float),
                 np.ascontiguousarray(stress_eq, dtype=float), areal, per_design(dt, n), eT, per_design(D0, n), tau, G,
                 sigma_0, field_scale, per_design(eps, n), np.log(end_lam), end_lam, e_ends, D_ends, s_end, q)
    return e_ends.transpose(0, 2, 1), D_ends, s_end, tuple(q)


def march_compiled(branches, lam, dt, e0, end_lam):
    """The compiled engine's leg of equal-biaxial branches (``step_leg``'s with ``values``, without the stages'
    viscous stretches), and their stress at the steps' ends: lam the driven stretch at the stage times (steps,
    stages, n), end_lam at the steps' ends (steps + 1, n). Returns (the viscous stretches at the steps' ends (steps +
    1, n, components), the branches' ``state_values`` at the stages, their stress at the ends, sum G_i (x_i^2 -
    x_i^-4) at the stages (their stress times lambda, what :func:`stage_integrals_compiled` reads))."""
    kernels = _kernels()
    n, eT, tau, G = _problems(e0, branches)
    steps = lam.shape[0]
    lam, end_lam = np.ascontiguousarray(lam, dtype=float), np.ascontiguousarray(end_lam, dtype=float)
    e_ends, s_end = np.empty((steps + 1, eT.shape[0], n)), np.empty((steps + 1, n))
    SB, VB = np.empty((steps, len(C), n)), np.empty((steps, len(C), n))
    kernels.march(np.log(lam), np.log(end_lam), end_lam, tau, G, eT, per_design(dt, n), e_ends, SB, VB, s_end)
    s_br = SB / lam
    return e_ends.transpose(0, 2, 1), (s_br, s_br, VB), s_end, SB


def stage_integrals_compiled(lam, lam_dot, stress_eq, SB, VB, D, dt, leakage, eps):
    """The compiled engine's integrals of an equal-biaxial leg per step (``core.rate._power``'s by the method's
    weights: mechanical, viscous, leakage, the circuit's flow term), (4, steps, n): lam, lam_dot, stress_eq (the
    film's stress at no charge) and the charge D at the stage times (steps, stages, n), SB and VB the branches' (from
    :func:`march_compiled`)."""
    kernels = _kernels()
    n = lam.shape[2]
    _, sigma_0, field_scale = _leaking(leakage, n)
    q = np.empty((4, lam.shape[0], n))
    kernels.stage_integrals(np.ascontiguousarray(lam, dtype=float), np.ascontiguousarray(lam_dot, dtype=float),
                            np.ascontiguousarray(stress_eq, dtype=float), SB, VB, np.ascontiguousarray(D, dtype=float),
                            np.zeros(n), per_design(dt, n), leakage is not None, sigma_0, field_scale,
                            per_design(eps, n), q)
    return q


def series_coefficients(to_coefficients, values):
    """The Chebyshev coefficients (quantities, terms, n) of series given at their nodes (quantities, nodes, n), by the
    matrix to_coefficients (terms, nodes): the compiled engine's (``compiled.series_coefficients``)."""
    values = np.ascontiguousarray(values, dtype=float)
    coef = np.empty((values.shape[0], to_coefficients.shape[0], values.shape[2]))
    _kernels().series_coefficients(to_coefficients, values, coef)
    return coef


def _areal_where_leaking(leakage, loading, lam):
    """The areal stretch at the stage times lam (steps, stages, n) a kernel steps the leaking charge with, or (0,
    stages, n) where nothing leaks (the charge held)."""
    if leakage is None:
        return np.empty((0,) + lam.shape[1:])
    return np.ascontiguousarray(loading.areal_stretch(lam))


def _leaking(leakage, m: int):
    """(whether each problem leaks, its sigma_0 and its field scale; ones without leakage)."""
    if leakage is None:
        ones = np.ones(m)
        return np.zeros(m, bool), ones, ones
    return np.ones(m, bool), per_design(leakage.sigma_0_S_per_m, m), per_design(leakage.field_scale_V_per_m, m)


def _problems(e0, branches):
    """(problems, the viscous stretches and the branches' relaxation times and moduli, component-major)."""
    m = np.shape(e0)[0]
    N = branches.count

    def columns(x):  # (m, N) component-major; x * ones((m, N)) is x itself where it has that shape
        x = np.asarray(x)
        return np.ascontiguousarray((x if x.shape == (m, N) and x.dtype == float else x * np.ones((m, N))).T)

    return m, np.ascontiguousarray(np.asarray(e0, float).T), columns(branches.relaxation_times_s), \
        columns(branches.shear_moduli_Pa)


def steady_state_compiled(branches, ramp_stretch, dts, e, tol: float, newton_iterations: int, repetitions: int):
    """The compiled engine's periodic steady state of equal-biaxial branches (``core.rate.periodic_steady_state``'s
    method in one call): ramp_stretch, each ramp's stretch at its stage times (steps, stages, n); dts, each ramp's
    step (n,); e (n, components) the start. Returns (e, found, change, contraction, iterations, whether repetition
    was needed)."""
    kernels = _kernels()
    m, eT, tau, G = _problems(e, branches)
    K = eT.shape[0]
    out, contraction = np.empty((K, m)), np.empty((K, m))
    found, change = np.zeros(m, bool), np.empty(m)
    logs = np.log(np.stack(ramp_stretch))
    it, repeated = kernels.steady_state(logs, tau, G, np.stack([per_design(dt, m) for dt in dts]), eT,
                                        float(tol), int(newton_iterations), int(repetitions), out, found, change,
                                        contraction)
    return out.T.copy(), found, change, contraction.T.copy(), int(it), bool(repeated)


def split_steps_compiled(series, dt, e0, cap, mode0, mode1, corners: int, branches, leakage, eps, tie: float,
                         origin=0.0, scale=1.0):
    """The compiled engine's steps of the edge with corners inside (``core.rate._Edge.split_step``'s method in one
    call): series the steps' ``core.rate.StepSeries`` with their quadratures, each dt long (n,), the steps the part of
    them from origin over scale (per design: 0 and 1, the steps' own series; on a ramp's series, each step's place on
    it), e0 the viscous stretches at their starts (n, components), cap the charge held, mode0 and mode1 the edge's
    modes at their ends, tie how far below the level the edge is on another must be to take over from it (relative).
    Returns (the viscous stretches at their ends, the integrals per volume (mechanical, viscous, leakage, flow),
    the cap after)."""
    kernels = _kernels()
    m, e, tau, G = _problems(e0, branches)
    ones = np.ones(m)
    leaking, sigma_0, field_scale = _leaking(leakage, m)
    e_out, q, cap_out = np.empty_like(e), np.empty((4, m)), np.empty(m)
    modes = np.ones(m, np.int64)
    kernels.split_steps(np.asarray(dt, float) * ones, np.asarray(origin, float) * ones, np.asarray(scale, float) * ones,
                        e, np.asarray(cap, float) * ones, np.asarray(mode0, np.int64) * modes,
                        np.asarray(mode1, np.int64) * modes, int(corners), bool(branches.paired), tau, G, leaking,
                        sigma_0, field_scale, eps * ones, *series.kernel_arrays(), *series.quadratures, e_out, q,
                        cap_out, float(tie))
    return e_out.T.copy(), tuple(q), cap_out
