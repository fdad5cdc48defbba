"""The runner in time: every kind of the leg vocabulary (``cycles.vocabulary``) for a film with
viscoelastic branches and leakage (``core.rate``), the walk that composes a shape's declared legs into
one cycle in time, and what every cycle run in time shares: the periodic steady state, the first cycle
from a relaxed film, the energies dissipated, the balance with dissipation, the legs sampled in time,
the designs that dissipate nothing (the elastic engine's cycle, exactly), the columns and document keys.

A shape's form in time is :func:`in_time_form` of its class: :class:`InTime` beside it, built on first use.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache, cached_property

import numpy as np

from .. import limits
from ..arrays import per_design
from ..kinematics import Traced
from ..legs import ON_OR_INSIDE_BOUNDARY, charge_at_fixed_stretch, no_charge
from ..membrane import Membrane
from ..rate import (
    DEFAULT_STEPS,
    RampSeries,
    branch_stresses,
    branches_of,
    curves_sq,
    cycle_ramps,
    cycles_to_steady_state,
    find_open_circuit_end,
    leakage_of,
    periodic_steady_state,
    run_along_edge,
    run_driven,
    run_held,
    run_stretch,
    series_leg,
)
from . import vocabulary as V
from .base import CycleResult, CycleSpec, batch_size

#: a free width in time: sweeps of Newton's method on its traced lambda2 at most, and the largest |s2| (over the
#: film's small-strain shear modulus) that ends them
WIDTH_SWEEPS = 40
WIDTH_RTOL = 1e-10
#: above this |s2| / G after the sweeps, the width has not settled: no width holds the charge
WIDTH_UNSETTLED = 1e-6
#: sweeps without the largest |s2| halving after which a design's width is no longer settling, and the |s2| / G
#: still left after as many sweeps that shows it is not settling (settling widths are below 1e-6 by then)
WIDTH_STALL = 8
WIDTH_ASTRAY = 1e-3

#: the sweeps Anderson's acceleration of the traced widths remembers
WIDTH_MEMORY = 6


class _Anderson:
    """Anderson's acceleration of a fixed-point iteration x <- x + f(x) over the traced widths, per design: the
    next x from the last ``memory`` sweeps, the combination whose residual f is least (least squares per design).
    x and f are the widths and their changes at the legs' steps (stacked); an event moves a leg's steps from one
    sweep to the next, so the sweeps remembered are read at this sweep's stretches (each leg's widths and changes
    interpolated as functions of lambda1)."""

    def __init__(self, memory: int):
        self.memory, self.kept = memory, []

    def next(self, x, f, stretches):
        self.kept = (self.kept + [(x, f, stretches)])[-(self.memory + 1):]
        if len(self.kept) < 2:
            return x + f
        xs, fs = zip(*(self._at(x0, f0, s0, stretches) for x0, f0, s0 in self.kept))
        dX = np.stack([b - a for a, b in zip(xs[:-1], xs[1:])], axis=-1)  # (M, n, m)
        dF = np.stack([b - a for a, b in zip(fs[:-1], fs[1:])], axis=-1)
        A = np.einsum("knm,knp->nmp", dF, dF)
        rhs = np.einsum("knm,kn->nm", dF, f)
        scale = np.einsum("nmm->n", A)[:, None, None]
        A = A + 1e-12 * scale * np.eye(A.shape[-1])  # (rank-deficient histories: a least-norm combination)
        with np.errstate(all="ignore"):
            gamma = np.linalg.solve(A, rhs[..., None])[..., 0]
        gamma = np.where(np.isfinite(gamma), gamma, 0.0)
        return x + f - np.einsum("knm,nm->kn", dX + dF, gamma)

    @staticmethod
    def _at(x, f, stretches, now):
        """A remembered sweep's (x, f) at this sweep's stretches."""
        if all(a is b for a, b in zip(stretches, now)):
            return x, f
        out_x, out_f, at = [], [], 0
        for lam, lam_now in zip(stretches, now):
            rows = slice(at, at + lam.shape[0])
            at += lam.shape[0]
            same = np.array_equal(lam, lam_now)
            for values, out in ((x[rows], out_x), (f[rows], out_f)):
                out.append(values if same else Traced.of([(lam, values)]).transverse(lam_now)[0])
        return np.concatenate(out_x), np.concatenate(out_f)


#: batches up to this size compute the first cycle from a relaxed film with the steady one (in one batch,
#: almost free where the per-step overhead dominates); larger ones when it is first asked for
FIRST_CYCLE_ALONG_UP_TO = 16


def constant_leg(leg, stress_Pa, transverse_Pa=None):
    """An instantaneous leg (priming, discharge) with the branches' stress it carries, constant along it
    [Pa] (along 1, and along 2: the same unless given)."""
    def constant(values):
        return lambda points, idx: (values if idx is None else values[np.atleast_1d(idx)])[None, :]

    return replace(leg, stress_offset=constant(stress_Pa),
                   transverse_offset=None if transverse_Pa is None else constant(transverse_Pa))


def stored_change_J(membrane: Membrane, branches, lam, e_start, e_end):
    """V0 times the change of the branches' stored energy at stretch lam from e_start to e_end [J]."""
    if not branches.count:
        return np.zeros(np.size(lam))
    return membrane.volume_m3 * (branches.strain_energy(lam, e_end) - branches.strain_energy(lam, e_start))


@dataclass
class _WalkInTime:
    """What a walk along a shape's legs in time carries from leg to leg, per design (arrays (n,))."""

    membrane: Membrane
    spec: CycleSpec
    branches: object
    leakage: object
    ramps: tuple
    steps: int
    prime_to: str
    lam: np.ndarray
    D: np.ndarray
    e: np.ndarray  # ln of the viscous stretches (n, branches)
    t: np.ndarray  # the time [s] from a
    branch_stress: np.ndarray  # the branches' stress at the current state [Pa]
    transverse_stress: np.ndarray  # the same along 2 [Pa]
    series: list
    energies: list
    extra: dict
    #: the charge of the state a leg starts from, as the leg has it, when that differs from the walk's
    started_at: np.ndarray = None
    #: the relaxation's series, which its legs on one film share (rate.RampSeries)
    relaxation: RampSeries = None

    @cached_property
    def bounds(self):
        """The spec's bounds, one object for the walk (what the core finds of them is kept on it)."""
        return self.spec.bounds


def _relaxation(w: _WalkInTime) -> RampSeries:
    if w.relaxation is None:
        w.relaxation = RampSeries(w.membrane, w.branches, w.bounds, w.ramps[1])
    return w.relaxation


def _series(w: _WalkInTime, name, s, energies, guarantees=frozenset(), ends_with_discharge=False, charge_held=False):
    w.series.append(s)
    w.energies.append(energies)
    w.e, w.lam, w.t = s.e_end, s.lam[-1], s.t[-1]
    w.D = np.zeros_like(w.lam) if ends_with_discharge else s.D[-1]
    w.branch_stress = s.branch_stress[-1]
    w.transverse_stress = s.transverse_branch_stress[-1]
    return series_leg(name, w.membrane, s, energies, guarantees, ends_with_discharge, charge_held)


def _t_stretch(w: _WalkInTime, name):
    up = w.ramps[0]
    leg = _series(w, name, *run_stretch(w.membrane, w.branches, up, w.e, w.steps), no_charge(w.membrane))
    w.lam = per_design(w.spec.lambda_m, np.size(w.lam))  # exactly (the ramp's last sample may round off it)
    return leg


def _at_bottom(w: _WalkInTime, leg):
    w.lam = per_design(w.spec.lambda_min, np.size(w.lam))  # exactly (the ramp's last sample may round off it)
    return leg


def _t_prime(w: _WalkInTime, name):
    n = np.size(w.lam)
    if w.prime_to == V.PRIME_TO_EDGE:  # to the lowest limit, the branches' stress in the tension ones
        force = np.broadcast_to(np.asarray(w.spec.force_control, bool), (n,))
        D_c = np.sqrt(np.maximum(np.min(curves_sq(w.membrane, w.bounds, w.lam, w.branch_stress, force,
                                                  w.transverse_stress), axis=0), 0.0))
    else:
        D_c = w.membrane.displacement_at_voltage(w.lam, w.spec.phi_in_V) * np.ones(n)
    leg = constant_leg(charge_at_fixed_stretch(name, w.membrane, w.lam, w.D, D_c), w.branch_stress,
                       w.transverse_stress)
    w.D = D_c
    return leg


def _t_open_until_limit(w: _WalkInTime, name):
    down = w.ramps[1]
    # the march only brackets the event (a root finder places it): half the steps do
    end = find_open_circuit_end(w.membrane, w.branches, w.leakage, w.bounds, down, w.e, w.D,
                                max(w.steps // 2, 16), shared=_relaxation(w))
    w.extra.update(event=end.event, started_outside=end.started_outside)
    s, energies = run_held(w.membrane, w.branches, w.leakage, down, w.e, w.D, w.t, end.t, w.steps)
    return _series(w, name, s, energies, ON_OR_INSIDE_BOUNDARY, charge_held=True)


def _t_along_edge(w: _WalkInTime, name):
    down = w.ramps[1]
    t_end = down.start_s + down.duration_s
    s, energies = run_along_edge(w.membrane, w.branches, w.leakage, w.bounds, down, w.e, w.D, w.t, t_end,
                                 w.steps, shared=_relaxation(w))
    # the state it starts from as this leg has it: on the limit it met (the open circuit's last step,
    # integrated on its own grid, can end a rounding past it, 1e-9 or so)
    w.started_at = s.D[0]
    return _series(w, name, s, energies, frozenset({limits.BREAKDOWN}), ends_with_discharge=True)


def _t_relax_open(w: _WalkInTime, name):
    down = w.ramps[1]
    s, energies = run_held(w.membrane, w.branches, w.leakage, down, w.e, w.D, w.t, down.start_s + down.duration_s,
                           w.steps)
    return _at_bottom(w, _series(w, name, s, energies, charge_held=True))


def _t_relax_on_edge(w: _WalkInTime, name):
    down = w.ramps[1]
    n = np.size(w.lam)
    force = np.broadcast_to(np.asarray(w.spec.force_control, bool), (n,))
    s, energies = run_along_edge(w.membrane, w.branches, w.leakage, w.bounds, down, w.e, w.D, w.t,
                                 down.start_s + down.duration_s, w.steps, force, _relaxation(w))
    # run_along_edge discharges what is left; here the DISCHARGE leg does
    eps = w.membrane.permittivity_F_per_m * np.ones(n)
    a = w.membrane.areal_stretch(s.lam[-1])
    energies = replace(energies, electrical=energies.electrical + s.D[-1] ** 2 / (2.0 * eps * a * a))
    return _at_bottom(w, _series(w, name, s, energies, frozenset({limits.BREAKDOWN})))


def _t_driven(w: _WalkInTime, name, displacement):
    down = w.ramps[1]
    s, energies = run_driven(w.membrane, w.branches, w.leakage, down, w.e, w.t, down.start_s + down.duration_s,
                             w.steps, displacement)
    return _at_bottom(w, _series(w, name, s, energies))


def _t_relax_at_voltage(w: _WalkInTime, name):
    phi = w.spec.phi_in_V
    return _t_driven(w, name, lambda lam: w.membrane.displacement_at_voltage(lam, phi))


def _t_relax_at_field(w: _WalkInTime, name):
    field = w.membrane.true_field(w.lam, w.D)
    return _t_driven(w, name, lambda lam: w.membrane.displacement_at_true_field(lam, field))


def _t_discharge(w: _WalkInTime, name):
    n = np.size(w.lam)
    leg = constant_leg(charge_at_fixed_stretch(name, w.membrane, w.lam, w.D, np.zeros(n)), w.branch_stress,
                       w.transverse_stress)
    w.D = np.zeros(n)
    return leg


#: the kinds at fixed stretch (instantaneous in time)
_AT_FIXED_STRETCH = frozenset({V.PRIME, V.DISCHARGE})
#: the kinds whose charge follows the edge of the allowable region
_ON_EDGE = frozenset({V.ALONG_EDGE, V.RELAX_ON_EDGE})
#: the relative step in lambda2 of the edge's sensitivity to the traced width (central differences)
_EDGE_STEP = 1e-6


def _edge_sq(m, b, bounds, lam, e, force):
    """The lowest limit curve D^2 at stretches lam (steps + 1, n) on a traced film, its branches' stress at e."""
    s1, s2 = branch_stresses(b, lam, e)
    f = None if force is None else np.broadcast_to(np.asarray(force, bool), lam.shape[-1:])
    return np.min(curves_sq(m, bounds, lam, s1, f, s2), axis=0)


def _edge_sensitivity(m, b, bounds, lam, l2, e, force):
    """d(the lowest limit curve's D^2)/dlambda2 at fixed lambda1 and viscous stretches, by central differences
    of the traced width."""
    out, L = [], m.loading
    for sign in (1.0, -1.0):
        shifted = Traced(L.lo, L.hi, tuple(v * (1.0 + sign * _EDGE_STEP) for v in L.values))
        mm = replace(m, loading=shifted)
        out.append(_edge_sq(mm, replace(b, loading=shifted), bounds, lam, e, force))
    return (out[0] - out[1]) / (2.0 * _EDGE_STEP * l2)


def _on(w: _WalkInTime, film):
    """Put the walk on a traced film ((film, branches): lambda2 traced along its leg), with the branches' stress
    of the state where it is."""
    w.membrane, w.branches = film
    w.branch_stress, w.transverse_stress = branch_stresses(w.branches, w.lam * np.ones(np.size(w.lam)), w.e)


#: Newton's iterations at most of a step's own width (:func:`_width_root`), and the largest change in ln lambda2 of one
_ROOT_ITERATIONS = 12
_ROOT_STEP = 0.3


def _width_root(result, kind, m, b, s, l2):
    """s2 at a leg's steps (series s, run on the traced film (m, b) with widths l2), and the root of s2 = 0 at each
    step with its stretch and viscous stretches held: Newton's method in ln lambda2 with the charge as its leg
    sets it (held; at a battery D ~ a^2; at a true field D ~ a; on the edge, where the charge is on the lowest
    limit curve, that curve's D, by central differences in lambda2)."""
    lam, D2, e = s.lam, s.D**2, s.e_ends
    eps = m.permittivity_F_per_m
    material = result.membrane.material
    force = (result.spec.force_control if kind == V.RELAX_ON_EDGE else None)
    on_edge = None  # (on the edge: where the leg's charge is at the lowest curve, read at the first iteration)
    power = {V.RELAX_AT_VOLTAGE: 4.0, V.RELAX_AT_FIELD: 2.0}.get(kind, 0.0)  # D^2 ~ l2^power at fixed lambda1
    x, s2_start = np.array(l2, float), None
    for _ in range(_ROOT_ITERATIONS):
        film = _at_width(m, b, lam, x)
        d2 = D2 * (x / l2) ** power
        dd2 = power * d2 / x
        if kind in _ON_EDGE:  # (D^2 = max(0, the lowest curve): no charge left where it falls below zero)
            curve = _edge_sq(*film, result.spec.bounds, lam, e, force)
            if on_edge is None:
                on_edge = D2 >= curve * (1.0 - 1e-9)
            slope = np.where(curve > 0, _edge_sensitivity(*film, result.spec.bounds, lam, x, e, force), 0.0)
            d2, dd2 = np.where(on_edge, np.maximum(curve, 0.0), d2), np.where(on_edge, slope, dd2)
        w = material.planar(lam, x, 2, False)
        s_br = film[1].transverse_stress(lam, e) if b.count else 0.0
        k_br = film[1].transverse_stiffness(lam, e) if b.count else 0.0
        q = d2 / (eps * lam**2 * x**3)
        r = w[2] + s_br - q
        if s2_start is None:
            s2_start = r
        dr = w[5] + k_br + 3.0 * q / x - dd2 / (eps * lam**2 * x**3)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.clip(r / (dr * x), -_ROOT_STEP, _ROOT_STEP)  # in ln lambda2
        step = np.where(np.isfinite(step), step, 0.0)
        x = x * np.exp(-step)
        if np.all(np.abs(step) < 1e-14):
            break
    return s2_start, x


def _at_width(m, b, lam, l2):
    """The traced film (m, b) with its widths at the steps lam set to l2."""
    traced = Traced.of([(lam, l2)])
    return replace(m, loading=traced), replace(b, loading=traced)


def _springs(film, lam, e):
    """W_eq and the branches' springs [J/m^3] at the film's traced lambda2 (viscous stretches e)."""
    m, b = film
    return m.strain_energy(lam) + (b.strain_energy(lam, e) if b.count else 0.0)


def _traced_leg(w: _WalkInTime, k: int, kind, name, films):
    """Leg k of a free width, run on its film (``films[k]``: its lambda2 traced along it; a leg at fixed stretch
    runs on the next leg's film when it primes, on the last one's when it discharges). Charge put on or drawn off
    at fixed lambda1 moves lambda2 from one film's to the next one's with the branches frozen and s2 = 0 on the
    way (the width does no work): its electrical work is the change of F, the springs included, not of the
    Maxwell term alone."""
    lam, e = w.lam * np.ones(np.size(w.lam)), w.e
    before = _springs(films[k - 1], lam, e) if kind == V.PRIME else None
    _on(w, films[k])
    leg = LEGS[kind](w, name)
    if kind == V.PRIME:
        jump = _springs(films[k], lam, e) - before
    elif kind == V.DISCHARGE or leg.ends_with_discharge:  # on to the next leg's film, uncharged
        lam = w.lam * np.ones(np.size(w.lam))
        jump = _springs(films[(k + 1) % len(films)], lam, w.e) - _springs(films[k], lam, w.e)
    else:
        return leg
    return replace(leg, electrical_work_J=leg.electrical_work_J + w.membrane.volume_m3 * jump)


#: the form in time of every kind of the vocabulary
LEGS = {V.STRETCH: _t_stretch, V.PRIME: _t_prime, V.OPEN_UNTIL_LIMIT: _t_open_until_limit,
        V.ALONG_EDGE: _t_along_edge, V.RELAX_OPEN: _t_relax_open, V.RELAX_AT_VOLTAGE: _t_relax_at_voltage,
        V.RELAX_AT_FIELD: _t_relax_at_field, V.RELAX_ON_EDGE: _t_relax_on_edge, V.DISCHARGE: _t_discharge}
assert set(LEGS) == set(V.LEG_KINDS)


@dataclass(frozen=True)
class InTime(CycleResult):
    """A cycle run in time. Beside the elastic shape's fields (per design):

    viscous_J, leakage_J: energy dissipated per cycle [J]; stored_change_J: V0 times the change of the
    branches' stored energy over the cycle [J] (zero at the steady state);
    state_stress_offset_Pa: the branches' stress at each state [Pa]; series: the legs run in time, sampled
    (``core.rate.Series``); start_log_xi: ln of the viscous stretches at a (n, branches);
    steady_found, steady_change, steady_iterations, cycles_to_steady: the periodic steady state (found,
    the last change of ln xi over a cycle, the solver's iterations, the cycles a relaxed film takes to
    reach it); steps: time steps per leg. ``first_cycle``: the first cycle from a relaxed, uncharged film.
    """

    #: the shape's elastic class (the quasi-static engine's): set by :func:`in_time_form`
    elastic_form = None

    viscous_J: np.ndarray = None
    leakage_J: np.ndarray = None
    stored_change_J: np.ndarray = None
    state_stress_offset_Pa: dict = None
    #: the branches' stress along 2 at each state [Pa] (None: as along 1, equal-biaxially)
    state_transverse_offset_Pa: dict = None
    series: tuple = None
    start_log_xi: np.ndarray = None
    steady_found: np.ndarray = None
    steady_change: np.ndarray = None
    steady_iterations: np.ndarray = None
    cycles_to_steady: np.ndarray = None
    steps: int = DEFAULT_STEPS
    #: a free width: the largest |s2| left at the steps of the legs, over the film's shear modulus [-]
    width_residual: np.ndarray = None
    #: a free width: the film of each leg, its lambda2 traced along it (:class:`~degcli.core.kinematics.Traced`)
    leg_films: tuple = None

    @classmethod
    def run(cls, membrane: Membrane, spec: CycleSpec, steps: int = DEFAULT_STEPS) -> "InTime":
        n = batch_size(membrane, spec)
        spec = spec.broadcast(n)
        if membrane.loading.free:
            return cls._run_free(membrane, spec, steps)
        branches, leakage = branches_of(membrane, n), leakage_of(membrane, n)
        ramps = cycle_ramps(spec, n)
        relaxed = branches.relaxed(spec.lambda_min)
        steady = periodic_steady_state(branches, ramps, relaxed, steps)
        together = n <= FIRST_CYCLE_ALONG_UP_TO
        approach = dict(steady_found=steady.found, steady_change=steady.change,
                        steady_iterations=np.full(n, steady.iterations),
                        cycles_to_steady=cycles_to_steady_state(relaxed, steady), steps=steps)
        if together:  # the steady and the first cycle as one batch of 2n: about the cost of one for small n
            twice = np.concatenate([np.arange(n), np.arange(n)])
            m2, s2 = membrane.take(twice), spec.take(twice)
            both = cls._one_cycle(m2, s2, branches_of(m2, 2 * n), leakage_of(m2, 2 * n), cycle_ramps(s2, 2 * n),
                                  np.concatenate([steady.e, relaxed]), steps)
            main = both.take(np.arange(n), membrane=membrane, spec=spec, **approach)  # (each half's: the batch's own)
        else:
            main = replace(cls._one_cycle(membrane, spec, branches, leakage, ramps, steady.e, steps), **approach)
        main = main._exact_where_elastic()
        if together:  # the first cycle's half of the batch, a result of its own when first asked for
            main.__dict__["_first_of"] = both
        return main

    @classmethod
    def _run_free(cls, membrane: Membrane, spec: CycleSpec, steps: int) -> "InTime":
        """A free width (uniaxial) in time: its steady cycle, and its first from a relaxed film."""
        n = spec.lambda_m.size
        if np.any(spec.cosine_profile):  # (lambda2 is traced as a function of lambda1, which must move throughout)
            raise ValueError("a free width runs in time with linear ramps only (cosine_profile: False)")
        main, steady = cls._free_cycle(membrane, spec, steps)
        main = main._without_unsettled()
        relaxed = branches_of(membrane, n).relaxed(spec.lambda_min)
        main = replace(main, steady_found=steady.found & (main.width_residual <= WIDTH_RTOL),
                       steady_change=steady.change, steady_iterations=np.full(n, steady.iterations),
                       cycles_to_steady=cycles_to_steady_state(relaxed, steady), steps=steps)
        return main._exact_where_elastic()

    def _without_unsettled(self) -> "InTime":
        """The cycle with the designs whose traced width did not settle (|s2| above WIDTH_UNSETTLED of the shear
        modulus somewhere: no width holds s2 = 0 at the charge, the strip runs away) given no states: their charge
        nan (the stability test fails a state that does not exist, as a free width's elastic cycle has it) and
        their energies nan."""
        bad = ~(self.width_residual <= WIDTH_UNSETTLED)
        if not bad.any():
            return self

        def none(values):
            return np.where(bad, np.nan, values)

        legs = tuple(replace(leg, mechanical_work_J=none(leg.mechanical_work_J),
                             electrical_work_J=none(leg.electrical_work_J)) for leg in self.legs)
        return replace(self, displacement={k: none(v) for k, v in self.displacement.items()}, legs=legs,
                       viscous_J=none(self.viscous_J), leakage_J=none(self.leakage_J))

    @classmethod
    def _free_cycle(cls, membrane: Membrane, spec: CycleSpec, steps: int, e_start=None):
        """One cycle of a free width: lambda2 traced along each leg in time (a function of lambda1 there: the
        stretch is monotone on a leg), the leg run on that film, and the traces put right by Newton's method on
        s2 = 0 at every step (accelerated by Anderson's method over the sweeps), until the largest |s2| is
        WIDTH_RTOL of the shear modulus. Each sweep runs the cycle from its periodic steady state (the
        relaxation's legs joined into one film for it) or from ``e_start`` (ln xi at a). Returns (the cycle, the
        steady state of the last sweep)."""
        n = spec.lambda_m.size
        ramps = cycle_ramps(spec, n)
        leakage = leakage_of(membrane, n)
        timed = cls._timed_legs()
        # to begin with: the relaxed film's width, each relaxing leg over the whole relaxation
        nodes = [r.stretch(r.start_s + r.duration_s * np.linspace(0.0, 1.0, steps + 1)[:, None]) for r in ramps]
        stretches = [nodes[0 if cls.leg_kinds[k] == V.STRETCH else 1] for k in timed]
        x = np.concatenate([membrane.loading.uncharged_transverse(lam) for lam in stretches])
        G = membrane.material.shear_modulus() * np.ones(n)
        history = _Anderson(WIDTH_MEMORY)
        steady = None
        best, improved = np.full(n, np.inf), np.zeros(n, int)  # a design's least |s2| yet, and its sweep
        for sweep in range(WIDTH_SWEEPS):
            films, joined = cls._films(membrane, n, x, stretches, timed)
            if e_start is None:  # (from the last sweep's steady state: Newton's method there needs a step or two)
                start = films[timed[0]][1].relaxed(spec.lambda_min) if steady is None else steady.e
                steady = periodic_steady_state((films[timed[0]][1], joined[1]), ramps, start, steps,
                                               guess=steady is None)
                e0 = steady.e
            else:
                e0 = e_start
            result = cls._one_cycle(membrane, spec, None, leakage, ramps, e0, steps, (membrane, films))
            residual, x, step, stretches = cls._retrace(result, films, G)
            gained = residual < 0.5 * best
            best, improved = np.where(gained, residual, best), np.where(gained, sweep, improved)
            # done: every design settled, or no longer settling (nan, or no halving over WIDTH_STALL sweeps)
            stalled = (~np.isfinite(residual) | (sweep - improved >= WIDTH_STALL)
                       | ((sweep >= WIDTH_STALL) & (residual > WIDTH_ASTRAY)))
            if np.all(~(residual > WIDTH_RTOL) | stalled):
                break
            root = x + step
            x = np.clip(history.next(x, step, stretches), 0.5 * root, 2.0 * root)  # (a combination stays near)
        return replace(result, width_residual=residual), steady

    @classmethod
    def _films(cls, membrane, n, x, stretches, timed):
        """The film of every leg from the widths x at its steps (stacked over the timed legs), and the
        relaxation's legs joined into one (the steady state's map runs the whole ramp at once)."""
        films, pieces, at = [None] * len(cls.leg_kinds), [], 0
        for k, lam in zip(timed, stretches):
            y = x[at:at + lam.shape[0]]
            at += lam.shape[0]
            m = replace(membrane, loading=Traced.of([(lam, y)]))
            films[k] = (m, branches_of(m, n))
            if cls.leg_kinds[k] != V.STRETCH:
                pieces.append((lam, y))
        for k, kind in enumerate(cls.leg_kinds):  # at fixed stretch: on the next leg's film, or the last one's
            if kind == V.PRIME:
                films[k] = films[(k + 1) % len(films)]
            elif kind == V.DISCHARGE:
                films[k] = films[k - 1]
        m = replace(membrane, loading=Traced.of(pieces[::-1]))
        return films, (m, branches_of(m, n))

    @classmethod
    def _retrace(cls, result: "InTime", films, G):
        """s2 at every step of the legs run on the traced films, and the width each step would have on its own: the
        root of s2 = 0 at the step's stretch and viscous stretches, its charge as its leg sets it (held; a
        battery's, D ~ a^2; a true field's, D ~ a; on the edge, the lowest limit curve where the charge is on it).
        Returns (the largest |s2| / G per design, the widths at the timed legs' steps stacked, the changes to those
        roots, the legs' stretches there)."""
        widths, changes, stretches = [], [], []
        worst = np.zeros(result.size)
        for k, s in zip(cls._timed_legs(), result.series):
            m, b = films[k]
            l2 = m.loading.transverse_stretch(s.lam)
            s2, root = _width_root(result, cls.leg_kinds[k], m, b, s, l2)
            worst = np.fmax(worst, np.max(np.abs(s2), axis=0) / G)
            widths.append(l2)
            changes.append(root - l2)
            stretches.append(s.lam)
        return worst, np.concatenate(widths), np.concatenate(changes), stretches

    @classmethod
    def _one_cycle(cls, membrane, spec, branches, leakage, ramps, e0, steps, traced=None) -> "InTime":
        """One cycle from the viscous stretches e0 at a: the shape's declared legs walked in time. traced: a free
        width's films ((film, branches) of the stretch, of the relaxation: lambda2 traced along each,
        :class:`~degcli.core.kinematics.Traced`), the legs run on them (see :meth:`_run_free`)."""
        n = spec.lambda_m.size
        zero = np.zeros(n)
        if traced is not None:
            membrane, branches = traced[1][0]
        s1, s2 = branch_stresses(branches, per_design(spec.lambda_min, n), e0)
        w = _WalkInTime(membrane, spec, branches, leakage, ramps, steps, cls.prime_to, per_design(spec.lambda_min, n),
                        zero, np.array(e0, float), np.zeros(n), per_design(s1, n), per_design(s2, n), [], [], {})
        stretch, displacement, offsets, offsets2, legs = {}, {}, {}, {}, []
        for k, kind in enumerate(cls.leg_kinds):
            a, b = cls.states[k], cls.states[(k + 1) % len(cls.states)]
            if traced is not None and kind not in _AT_FIXED_STRETCH:  # on the film of the leg (state_film)
                _on(w, traced[1][k])
            # a state's branch stress: where the walk is (an instantaneous leg does not change it)
            stretch[a.key], displacement[a.key] = per_design(w.lam, n), per_design(w.D, n)
            offsets[a.key] = per_design(w.branch_stress, n)
            offsets2[a.key] = per_design(w.transverse_stress, n)
            name = f"{a.label}->{b.label}"
            if traced is None:
                legs.append(LEGS[kind](w, name))
            else:
                legs.append(_traced_leg(w, k, kind, name, traced[1]))
            if w.started_at is not None:
                displacement[a.key], w.started_at = w.started_at, None
        extra = w.extra
        for key, (lam, D) in cls.reference(membrane, spec, stretch, displacement).items():
            stretch[key], displacement[key], offsets[key] = per_design(lam, n), per_design(D, n), zero
            offsets2[key] = zero
        if traced is not None:  # the result: of the free strip itself, with the films its legs ran on
            membrane, branches = traced[0], traced[1][0][1]
            w.extra["leg_films"] = tuple(film for film, _ in traced[1])
        V0 = per_design(membrane.volume_m3, n)
        stored = stored_change_J(membrane, branches, spec.lambda_min, e0, w.e)
        return cls(membrane, spec, stretch, displacement, tuple(legs), **extra,
                   viscous_J=V0 * sum(x.viscous for x in w.energies), leakage_J=V0 * sum(x.leakage for x in w.energies),
                   stored_change_J=stored, state_stress_offset_Pa=offsets,
                   state_transverse_offset_Pa=offsets2 if branches.paired else None, series=tuple(w.series),
                   start_log_xi=np.array(e0, float))

    def _as_first_cycle(self, first: "InTime") -> "InTime":
        """The first cycle of this film as a result of its own: the film's approach to its steady state
        (found, iterations, cycles to it) as this cycle's, exact where elastic, its own first cycle."""
        first = replace(first, steady_found=self.steady_found, steady_change=self.steady_change,
                        steady_iterations=self.steady_iterations, cycles_to_steady=self.cycles_to_steady,
                        steps=self.steps)._exact_where_elastic()
        first.__dict__["first_cycle"] = first
        return first

    def _exact_where_elastic(self) -> "InTime":
        """The cycle with the designs whose film dissipates nothing given the elastic engine's, exactly."""
        elastic = np.flatnonzero(~np.broadcast_to(self.membrane.dissipative, (self.size,)))
        return self._with_elastic_rows(elastic) if elastic.size else self

    def _with_elastic_rows(self, rows: np.ndarray) -> "InTime":
        """Rows of the batch whose film dissipates nothing, replaced by the elastic engine's cycle (states,
        events and energies exact)."""
        el = self.elastic_form.run(self.membrane.take(rows), self.spec.take(rows))

        def put(arr, values):
            out = np.array(arr, copy=True)
            out[rows] = values
            return out

        stretch = {k: put(v, el.stretch[k]) for k, v in self.stretch.items()}
        displacement = {k: put(v, el.displacement[k]) for k, v in self.displacement.items()}
        if rows.size == self.size:  # the whole batch: the elastic legs themselves, exact paths included
            legs = el.legs
            if self.leg_films is not None:  # (on the strip's own film: its width follows from each state)
                self = replace(self, leg_films=None)
        else:
            legs = tuple(replace(leg, mechanical_work_J=put(leg.mechanical_work_J, e.mechanical_work_J),
                                 electrical_work_J=put(leg.electrical_work_J, e.electrical_work_J))
                         for leg, e in zip(self.legs, el.legs))
        extra = {k: put(getattr(self, k), getattr(el, k)) for k in ("event", "started_outside") if hasattr(el, k)}
        return replace(self, stretch=stretch, displacement=displacement, legs=legs, **extra)

    # --- energies [J] and rates -----------------------------------------------------------
    @property
    def dissipated_viscous_J(self):
        return self.viscous_J

    @property
    def dissipated_leakage_J(self):
        return self.leakage_J

    @property
    def balance_residual(self):
        """(mechanical net + electrical net - stored change - dissipated) / (sum of |terms|) [-]."""
        terms = [leg.mechanical_work_J for leg in self.legs] + [leg.electrical_work_J for leg in self.legs]
        scale = sum(np.abs(t) for t in terms) + self.viscous_J + self.leakage_J + np.abs(self.stored_change_J)
        net = self.mechanical_net_J + self.electrical_net_J - self.stored_change_J - self.viscous_J - self.leakage_J
        return net / np.where(scale > 0, scale, 1.0)

    @cached_property
    def first_cycle(self) -> "InTime":
        """The first cycle from a relaxed, uncharged film (computed when first asked for, unless it was run with
        the steady one: see :meth:`run`)."""
        n = self.size
        both = self.__dict__.pop("_first_of", None)
        if both is not None:
            return self._as_first_cycle(both.take(np.arange(n, 2 * n), membrane=self.membrane, spec=self.spec))
        branches, leakage = branches_of(self.membrane, n), leakage_of(self.membrane, n)
        relaxed = branches.relaxed(self.spec.lambda_min)
        if self.membrane.loading.free:
            return self._as_first_cycle(self._free_cycle(self.membrane, self.spec, self.steps, relaxed)[0]
                                        ._without_unsettled())
        first = self._one_cycle(self.membrane, self.spec, branches, leakage, cycle_ramps(self.spec, n), relaxed,
                                self.steps)
        return self._as_first_cycle(first)

    @cached_property
    def elastic_reference(self) -> CycleResult:
        """The same design cycled infinitely slowly (W_eq alone, no leakage): the elastic engine's cycle."""
        return self.elastic_form.run(self.membrane.elastic(), self.spec)

    def leg_film(self, k: int) -> Membrane:
        return self.membrane if self.leg_films is None else self.leg_films[k]

    @classmethod
    def _timed_legs(cls) -> list[int]:
        """The legs run in time (those of ``series``, in order)."""
        return [k for k, kind in enumerate(cls.leg_kinds) if kind not in _AT_FIXED_STRETCH]

    def state_film(self, state) -> Membrane:
        """A free width's state is on the film of the leg that leaves it in time, or of the one that reached it
        (a leg at fixed stretch runs on the next film); a reference state, on the strip's own."""
        if self.leg_films is None:
            return self.membrane
        keys = [s.key for s in self.states]
        if state not in keys:
            return self.membrane
        k = keys.index(state)
        return self.leg_films[k - 1 if self.leg_kinds[k] in _AT_FIXED_STRETCH else k]

    def transverse_offset_Pa(self, state, idx=None):
        if self.state_transverse_offset_Pa is None:
            return self.stress_offset_Pa(state, idx)
        offset = self.state_transverse_offset_Pa[state]
        return offset if idx is None else np.asarray(offset)[idx]

    def stress_offset_Pa(self, state, idx=None):
        offset = self.state_stress_offset_Pa[state]
        return offset if idx is None else np.asarray(offset)[idx]

    def energy_items(self):
        items = super().energy_items()
        tail = {k: items.pop(k) for k in ("harvested", "harvested_ideal") if k in items}
        items["dissipated_viscous"] = ("dissipated in the viscoelastic branches", self.viscous_J)
        items["dissipated_leakage"] = ("dissipated by leakage through the film", self.leakage_J)
        items.update(tail)
        return items

    # --- what the tables, the JSON and the sweeps add --------------------------------------
    @property
    def slack_without_charge(self):
        """Per design: the film goes slack at some time with no charge on it (s_eq + branches < s_min at
        D = 0), at state a or during the relaxation: the branches lag behind a fast return."""
        s_min = self.spec.min_stress_Pa
        m = self.state_film("a")
        out = m.loading.stress(m.material, self.stretch["a"]) + self.state_stress_offset_Pa["a"] < s_min * (
            1.0 - limits.BOUNDARY_RTOL) - 1e-12
        if m.loading.clamped:
            out = out | (m.loading.transverse_stress(m.material, self.stretch["a"]) + self.transverse_offset_Pa("a")
                         < s_min * (1.0 - limits.BOUNDARY_RTOL) - 1e-12)
        for k, series in list(zip(self._timed_legs(), self.series))[1:]:
            m = self.leg_film(k)
            if m.loading.clamped:
                s2 = m.loading.transverse_stress(m.material, series.lam) + series.transverse_branch_stress
                out = out | np.any(s2 < s_min - 1e-9 * np.abs(s_min) - 1e-12, axis=0)
            s0 = m.loading.stress(m.material, series.lam) + series.branch_stress
            out = out | np.any(s0 < s_min - 1e-9 * np.abs(s_min) - 1e-12, axis=0)
        return out

    def summary_columns(self):
        cols = super().summary_columns()
        if "states.c.tension_margin_Pa" in cols:
            cols["states.c.tension_margin_Pa"] = cols["states.c.tension_margin_Pa"] + self.state_stress_offset_Pa["c"]
        if "states.c.transverse_tension_margin_Pa" in cols:
            cols["states.c.transverse_tension_margin_Pa"] = (cols["states.c.transverse_tension_margin_Pa"]
                                                             + self.transverse_offset_Pa("c"))
        return {**cols,
                "energy_J.dissipated_viscous": self.viscous_J,
                "energy_J.dissipated_leakage": self.leakage_J,
                "efficiency": self.efficiency,
                "power_W": self.power_W,
                "frequency_Hz": self.frequency_Hz,
                "cycles_to_steady_state": self.cycles_to_steady,
                "steady_state_found": self.steady_found,
                "slack_without_charge": self.slack_without_charge}

    def document_extras(self, i: int = 0):
        out = super().document_extras(i)
        out["steady_state"] = {"found": bool(self.steady_found[i]), "change": float(self.steady_change[i]),
                               "iterations": int(self.steady_iterations[i]),
                               "viscous_stretch_at_a": [float(x) for x in np.exp(self.start_log_xi[i])]}
        out["slack_without_charge"] = bool(self.slack_without_charge[i])
        return out

    def take(self, idx, **taken) -> "InTime":
        idx = np.atleast_1d(idx)
        series = tuple(s.take(idx) for s in self.series)
        films = self.leg_films is not None  # (a free width's films, and what is left of its width's residual)
        return CycleResult.take(
            self, idx, series=series,
            state_stress_offset_Pa={k: np.asarray(v)[idx] for k, v in self.state_stress_offset_Pa.items()},
            state_transverse_offset_Pa=None if self.state_transverse_offset_Pa is None else {
                k: np.asarray(v)[idx] for k, v in self.state_transverse_offset_Pa.items()},
            start_log_xi=self.start_log_xi[idx],
            leg_films=tuple(m.take(idx) for m in self.leg_films) if films else None,
            width_residual=self.width_residual[idx] if films else None, **taken)

    def time_series(self, i: int = 0) -> dict[str, np.ndarray]:
        """Design i over one cycle against time from a [s]: stretch, charge [C], voltage [V], nominal stress
        [Pa] (the instantaneous charging at b and the discharge at a are steps)."""
        one = np.array([i])
        m = self.membrane.take(one)
        parts = []
        timed = self._timed_legs()
        for k, s in enumerate(self.series):
            f = self.leg_film(timed[k]).take(one)
            t, lam, D, sb = s.t[:, i], s.lam[:, i], s.D[:, i], s.branch_stress[:, i]
            parts.append((t, lam, D, sb, f.nominal_stress(lam, D), f.voltage(lam, D)))
            if k == 0:  # the charging at b
                D_c = self.displacement["c"][i]
                fc = self.state_film("c").take(one)
                parts.append((t[-1:], lam[-1:], np.array([D_c]), sb[-1:], fc.nominal_stress(lam[-1:], D_c),
                              fc.voltage(lam[-1:], D_c)))
        t, lam, D, sb, _, _ = parts[-1]
        fa = self.state_film("a").take(one)
        parts.append((t[-1:], lam[-1:], np.zeros(1), sb[-1:], fa.nominal_stress(lam[-1:], 0.0),
                      fa.voltage(lam[-1:], 0.0)))  # the discharge at a
        t, lam, D, sb, s_el, phi = (np.concatenate([np.atleast_1d(v) for v in x]) for x in zip(*parts))
        return {"time_s": t, "stretch": lam, "charge_C": m.charge(D) * np.ones_like(t),
                "voltage_V": phi * np.ones_like(t), "nominal_stress_Pa": s_el + sb}


def runs_in_time_declared(cls) -> bool:
    """Whether a shape class runs in time: it is composed of the leg vocabulary (a shape with a ``run`` of
    its own is run by the quasi-static engine alone)."""
    return bool(getattr(cls, "leg_kinds", ())) and all(k in LEGS for k in cls.leg_kinds)


@cache
def in_time_form(cls):
    """The form in time of a composed shape class: :class:`InTime` beside it (one per class, built on first
    use); ValueError for a shape that is not composed of the leg vocabulary."""
    if not runs_in_time_declared(cls):
        raise ValueError(f"the {cls.shape} cycle does not run in time: it is not composed of the leg vocabulary")
    form = type(f"{cls.__name__}InTime", (InTime, cls), {
        "__module__": __name__, "__qualname__": f"{cls.__name__}InTime", "elastic_form": cls,
        "description": f"{cls.description}; run in time, with the film's viscoelastic branches and leakage"})
    return dataclass(frozen=True)(form)
