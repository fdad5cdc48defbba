"""The one verdict: is a computed cycle within its limits, and where is it not.

Every consumer asks :func:`verdict`: ``deg limits`` (its exit status and its list of violations),
``deg sweep`` (the "within limits" column and the best design), the optimiser and the Python API.
It works on a batch of designs at once.

A cycle is walked in order: state 0, leg 0, state 1, leg 1, ... Each state is checked against every
limit that counts (instability only under force control); each leg along ``VERDICT_POINTS``
samples of its path, except for the limits the leg guarantees by construction (a relaxation along
the edge of the allowable region cannot cross tension or breakdown). A state on a boundary is
within it (relative tolerance ``limits.BOUNDARY_RTOL``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import limits
from .arrays import first_true
from .cycles.base import CycleResult
from .margins import Margins, counted_limits, limit_names, slacks, state_margins, violated

#: Samples along each leg at which the verdict (and the worst margins of a leg) are evaluated.
VERDICT_POINTS = 32
#: whether a leg that offers screened samples (``Leg.screen``) is checked on them: the same verdict, with the
#: displacements found exactly only where a margin is close
SCREEN_LEGS = True


@dataclass(frozen=True)
class Violation:
    """A limit a cycle violates: where first (a state, or the first sample along a leg), the stretch and
    charge there [-, C] and the slack (ratio - 1, negative) of the limit."""

    limit: str
    kind: str  # "state" or "leg"
    where: str  # the state's label or the leg's name
    stretch: float
    charge_C: float
    slack: float


@dataclass(frozen=True)
class _Check:
    kind: str
    where: str
    limit: str
    bad: np.ndarray  # (n,) violated
    stretch: np.ndarray  # (n,) where first violated
    charge_C: np.ndarray
    slack: np.ndarray  # (n,) the least slack


@dataclass(frozen=True)
class Verdict:
    """The verdict on a batch of cycles: ``within_limits`` (n,), and :meth:`violations` of a design."""

    within_limits: np.ndarray
    checks: tuple[_Check, ...]

    def violations(self, i: int = 0) -> list[Violation]:
        """Every limit design i violates, each once, in the order the cycle meets them."""
        seen, out = set(), []
        for c in self.checks:
            if c.limit not in seen and bool(c.bad[i]):
                seen.add(c.limit)
                out.append(Violation(c.limit, c.kind, c.where, float(c.stretch[i]), float(c.charge_C[i]),
                                     float(c.slack[i])))
        return out

    def first_violated(self) -> np.ndarray:
        """Per design, the first limit the cycle violates (in the order it meets them), "" when none."""
        n = np.size(self.within_limits)
        out = np.full(n, "", dtype=object)
        for c in self.checks:
            new = (out == "") & np.broadcast_to(c.bad, (n,))
            out[new] = c.limit
        return out


def _counted(membrane, spec, n):
    force = np.broadcast_to(np.asarray(spec.force_control, bool), (n,))
    unstable = limits.instability_counts(membrane, force)
    return {name: (unstable if name == limits.INSTABILITY else np.ones(n, bool)) for name in limit_names(membrane)}, force


def leg_samples(result: CycleResult, k: int, points: int = VERDICT_POINTS, idx=None):
    """Leg k sampled for checks, (stretch, displacement), each (points, designs) or (1, designs) where
    constant along the leg; a final discharge (back to the next state) is left out: the next state is
    checked itself."""
    leg = result.legs[k]
    lam, D = np.atleast_2d(*leg.sample(points, idx))
    if leg.ends_with_discharge:
        lam, D = lam[:-1], D[:-1]
    return lam, D


def leg_offset_samples(result: CycleResult, k: int, points: int = VERDICT_POINTS, idx=None, transverse=False):
    """The stress besides s(lam, D) at the samples of :func:`leg_samples` [Pa] (0.0 for an elastic film);
    ``transverse``: along 2 (s2), None where the leg carries the same as along 1."""
    leg = result.legs[k]
    if transverse and leg.transverse_offset is None:
        return None
    if leg.stress_offset is None:
        return 0.0
    sample = leg.sample_transverse_offset if transverse else leg.sample_stress_offset
    off = np.atleast_2d(sample(points, idx))
    return off[:-1] if leg.ends_with_discharge else off


def state_charge_held(result: CycleResult, k: int) -> bool:
    """Whether state k is held by no voltage source: the legs on both sides of it hold or draw its charge
    (``Leg.charge_held``); a balloon's or a diaphragm's stability there is the fixed-charge one."""
    return bool(result.legs[k - 1].charge_held and result.legs[k].charge_held)


def verdict(result: CycleResult, points: int = VERDICT_POINTS, tolerance: float = limits.BOUNDARY_RTOL) -> Verdict:
    """Check every design of a batch of cycles against its limits. tolerance: the slack below zero that
    still counts as on a boundary (the optimiser asks with a stricter one, so that its optimum stays
    within the limits when written out and read back)."""

    def violated(slack):
        return np.asarray(slack) < -tolerance

    m, spec = result.membrane, result.spec
    n = result.size
    counted, force = _counted(m, spec, n)
    checks = []
    cols = np.arange(n)
    names_all = limit_names(m)
    unstable_any = bool(np.any(limits.instability_counts(m, force)))
    names_counted = [x for x in names_all if x != limits.INSTABILITY or unstable_any]
    for k, state in enumerate(result.states):
        lam, D = result.stretch[state.key], result.displacement[state.key]
        sl = slacks(result.state_film(state.key), lam, D, spec.breakdown_safety, spec.min_stress_Pa, names_counted,
                    result.stress_offset_Pa(state.key), result.transverse_offset_Pa(state.key), force,
                    state_charge_held(result, k))
        q = m.charge(D) * np.ones(n)
        for name in names_counted:
            s = np.broadcast_to(sl[name], (n,))
            checks.append(_Check("state", state.label, name, violated(s) & counted[name],
                                 np.broadcast_to(lam, (n,)), q, s))
        leg = result.legs[k]
        names = [x for x in names_all if x not in leg.guarantees
                 and (x != limits.INSTABILITY or unstable_any) and x != limits.RUPTURE]
        if names:
            # a leg whose samples may be screened (a free width's path along one curve), where only its instability
            # is checked: the displacements exactly where the instability is close (limits.emi_ratio_least)
            screened = SCREEN_LEGS and leg.screen is not None and names == [limits.INSTABILITY]
            exact = None
            if screened:
                lam, D, D_error, exact = leg.screen(points, None)
                if leg.ends_with_discharge:
                    lam, D, D_error = lam[:-1], D[:-1], D_error[:-1]
            else:
                lam, D = leg_samples(result, k, points)
                D_error = None
            sl = slacks(result.leg_film(k), lam, D, spec.breakdown_safety, spec.min_stress_Pa, names,
                        leg_offset_samples(result, k, points), leg_offset_samples(result, k, points, transverse=True),
                        force, leg.charge_held, least=tolerance, D_error=D_error, exact_D=exact)
            shape = np.broadcast_shapes(lam.shape, D.shape)
            lam, D = np.broadcast_to(lam, shape), np.broadcast_to(D, shape)
            for name in names:
                s = np.broadcast_to(sl[name], shape)
                bad = violated(s)
                first = first_true(bad)
                D_first = D[first, cols]
                if exact is not None:  # (a violation's first sample exactly; the first sample is exact already)
                    on = np.flatnonzero(first > 0)
                    D_first = D_first.copy()
                    D_first[on] = exact(first[on], on)
                checks.append(_Check("leg", leg.name, name, bad.any(axis=0) & counted[name], lam[first, cols],
                                     m.charge(D_first) * np.ones(n), s.min(axis=0)))
        # the stretch runs monotonically along every leg: rupture is crossed at the rupture stretch itself
        lam_r = np.broadcast_to(m.rupture_stretch, (n,))
        top = np.maximum(leg.start_stretch, leg.end_stretch)
        bad = violated(lam_r / top - 1.0)
        where = np.where(leg.end_stretch > leg.start_stretch, np.minimum(lam_r, top), leg.start_stretch)
        D_at = np.where(leg.end_stretch > leg.start_stretch, leg.end_displacement, leg.start_displacement)
        checks.append(_Check("leg", leg.name, limits.RUPTURE, bad, where * np.ones(n), m.charge(D_at) * np.ones(n),
                             lam_r / top - 1.0))
    bad = np.zeros(n, bool)
    for c in checks:
        bad |= c.bad
    return Verdict(~bad, tuple(checks))


def within_limits(result: CycleResult) -> np.ndarray:
    """(n,) True where the cycle is within all its limits."""
    return verdict(result).within_limits


@dataclass(frozen=True)
class LegWorst:
    """The worst margins along a leg, and the stretch where the binding one occurs."""

    worst: Margins
    at_stretch: float
    binding: str


def leg_worst(result: CycleResult, i: int = 0, points: int = VERDICT_POINTS) -> dict[str, LegWorst]:
    """For each leg of design i, the worst value of every margin along it (at the verdict's samples)."""
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    force = bool(np.ravel(spec.force_control)[0])
    out = {}
    for k, leg in enumerate(result.legs):
        along2 = leg_offset_samples(result, k, points, one, transverse=True)
        lam, D, off, off2 = np.broadcast_arrays(*leg_samples(result, k, points, one),
                                                leg_offset_samples(result, k, points, one),
                                                0.0 if along2 is None else along2)
        lam, D, off = lam[:, 0], D[:, 0], off[:, 0]
        off2 = None if along2 is None else off2[:, 0]
        mg = state_margins(result.leg_film(k).take(one), lam, D, spec.breakdown_safety, spec.min_stress_Pa, off, off2, force, leg.charge_held)
        slack_min = {n: float(np.min(mg.slack[n])) for n in limit_names(m)}
        binding = min(counted_limits(bool(limits.instability_counts(m, force)), limit_names(m)),
                      key=lambda n: slack_min[n])
        sl = np.asarray(mg.slack[binding])
        # the first sample at the least slack: a leg that rides a limit ties along it to rounding
        j = int(np.argmax(sl <= sl.min() + limits.BOUNDARY_RTOL)) if np.isfinite(sl.min()) else int(np.argmin(sl))
        worst = Margins(
            stretch=np.array(lam[j]),
            breakdown_ratio=np.min(mg.breakdown_ratio), tension_ratio=np.min(mg.tension_ratio),
            tension_margin_Pa=np.min(mg.tension_margin_Pa), emi_ratio=np.min(mg.emi_ratio),
            rupture_ratio=np.min(mg.rupture_ratio), in_fit_range=np.all(mg.in_fit_range),
            slack={n: np.array(v) for n, v in slack_min.items()},
            transverse_tension_margin_Pa=(None if mg.transverse_tension_margin_Pa is None
                                          else np.min(mg.transverse_tension_margin_Pa)),
        )
        out[leg.name] = LegWorst(worst, float(lam[j]), binding)
    return out


def state_violations(result: CycleResult, key: str, i: int = 0) -> list[str]:
    """The limits a state (e.g. the seed's ideal d) violates, output voltage included."""
    one = np.array([i])
    m, spec = result.state_film(key).take(one), result.spec.take(one)
    lam, D = result.stretch[key][one], result.displacement[key][one]
    sl = slacks(m, lam, D, spec.breakdown_safety, spec.min_stress_Pa,
                stress_offset_Pa=result.stress_offset_Pa(key, one),
                transverse_offset_Pa=result.transverse_offset_Pa(key, one), force=spec.force_control)
    out = [n for n in (limits.TENSION, limits.TRANSVERSE_TENSION, limits.BREAKDOWN) if n in sl and violated(sl[n][0])]
    phi_out = float(spec.phi_out_V[0])
    if not np.isnan(phi_out) and float(m.voltage(lam, D)[0]) > phi_out * (1.0 + limits.BOUNDARY_RTOL):
        out.append(limits.OUTPUT_VOLTAGE)
    if violated(sl[limits.RUPTURE][0]):
        out.append(limits.RUPTURE)
    return out


def limits_along_cycle(result: CycleResult, i: int = 0, points: int = VERDICT_POINTS) -> dict:
    """The limits a cycle run in time meets where it is: along its path, each limit evaluated with the
    stress its viscoelastic branches carry there (the region of the infinitely slow film is only a
    reference). ``breakdown_stress``: (stretch, nominal stress [Pa]) of the film charged to breakdown at the
    path's stretches; ``tension_charge``: (charge [C], voltage [V]) where it would lose tension. Empty for
    an elastic film (its limits are the region's own)."""
    if not np.isfinite(float(np.ravel(result.frequency_Hz)[i])):
        return {}
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    parts = []
    for k in range(len(result.legs)):
        lam, _ = leg_samples(result, k, points, one)
        off = np.broadcast_to(np.asarray(leg_offset_samples(result, k, points, one), float), lam.shape)
        f = result.leg_film(k).take(one)  # (a free width in time: on the leg's traced lambda2)
        lam, off = np.ravel(lam), np.ravel(off)
        D_B = np.sqrt(np.maximum(limits.breakdown_boundary_sq(f, lam, spec.breakdown_safety), 0.0))
        D_T = np.sqrt(np.maximum(limits.tension_boundary_sq(f, lam, spec.min_stress_Pa - off), 0.0))
        parts.append((lam, f.nominal_stress(lam, D_B) + off, m.charge(D_T), f.voltage(lam, D_T)))
    lam, s_B, q_T, phi_T = (np.concatenate(x) for x in zip(*parts))
    return {"breakdown_stress": (lam, s_B), "tension_charge": (q_T, phi_T)}
