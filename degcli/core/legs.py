"""Legs of a cycle: paths in the (stretch, displacement) plane and the work done on them.

Every leg reports the work done ON the film, per design of a batch [J]:

- mechanical ``W_leg = V0 * integral (s1 dlambda1 + s2 dlambda2)`` (``2 s dlam`` equal-biaxially),
- electrical ``E_leg = V0 * integral E_nom dD`` (= integral phi dQ).

Since F(lam, D) is a state function, ``W_leg + E_leg = V0 * (F(end) - F(start))``
for every leg. Energies are closed forms where the loading mode has them: differences of a
per-piece "potential" evaluated at the ends of each smooth piece of the path; elsewhere
Gauss-Legendre quadrature of a smooth piece (its corners are found first).

Leg builders here are the vocabulary of cycles; ``cycle.py`` composes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import limits
from .arrays import distinct, first_true, holds_designs, running_min
from .membrane import Membrane
from .pieces import FLAT, SUB_POINTS, crossing_partner, known_crossing, lowest_curve_work, piece_work
from .roots import find_root

# Boundary-path modes. A path along the edge of the allowable region follows one
# boundary curve at a time (a row of ``limits.CHARGE_LIMITS``), or holds its charge (open circuit)
# at a fixed level.
CURVE_TENSION = limits.ROW[limits.TENSION]
CURVE_BREAKDOWN = limits.ROW[limits.BREAKDOWN]
CURVE_OUTPUT = limits.ROW[limits.OUTPUT_VOLTAGE]
CURVE_TRANSVERSE = limits.ROW[limits.TRANSVERSE_TENSION]
#: the instability (EMI) boundary as a path mode (the upper edge under force control, ``core.envelope``)
CURVE_INSTABILITY = limits.ROW[limits.INSTABILITY]
#: the curves an open-circuit relaxation can meet
CURVE_NAMES = limits.CHARGE_LIMIT_NAMES[:limits.OPEN_CIRCUIT_EVENTS]
#: curves that reach zero charge where even the uncharged film is slack
TENSION_CURVES = (CURVE_TENSION, CURVE_TRANSVERSE)
EVENT_RELAXED = "relaxed"
#: no relaxation at all: the leg has no state to start from (a free width at a voltage it cannot hold)
EVENT_NONE = "none"
#: what can end an open-circuit relaxation; event code k names EVENT_NAMES[k], -1 is "relaxed"
EVENT_NAMES = CURVE_NAMES + (EVENT_RELAXED,)


def event_names(codes, started=None) -> np.ndarray:
    """Names of event codes (index into CURVE_NAMES, -1: relaxed), as an object array; "none" where
    ``started`` (per design, the relaxation had a state to start from) is False."""
    codes = np.asarray(codes)
    names = np.array(EVENT_NAMES, dtype=object)[np.where(codes < 0, len(CURVE_NAMES), codes)]
    if started is not None:
        names = np.where(np.asarray(started, bool), names, EVENT_NONE)
    return names

#: Points of the scan that brackets events below the top of a relaxation [-].
DEFAULT_SCAN_POINTS = 32
#: how many times finer a relaxation is scanned again where its scan turns back short of the held charge
REFINE = 8


#: Limits that hold along a leg by construction (no need to check its interior).
NO_CHARGE = frozenset({limits.BREAKDOWN, limits.INSTABILITY})


def no_charge(membrane: Membrane) -> frozenset:
    """What an uncharged leg guarantees: no breakdown, and no instability, except for a film driven by a
    pressure, which snaps through uncharged past its pressure's limit point (``core.ports``)."""
    return frozenset({limits.BREAKDOWN}) if membrane.port.pressure_driven else NO_CHARGE
ON_OR_INSIDE_BOUNDARY = frozenset({limits.BREAKDOWN, limits.TENSION, limits.TRANSVERSE_TENSION})


@dataclass(frozen=True)
class Leg:
    """One leg of a cycle, for a batch of designs.

    start_stretch, end_stretch [-]; start_displacement, end_displacement [C/m^2];
    mechanical_work_J, electrical_work_J: work done ON the film [J].
    path: ``path(points, idx) -> (stretch, displacement)``, the leg sampled at ``points`` along it
    (arrays of shape (points, len(idx)), or (1, len(idx)) for a quantity that is constant along it),
    for the designs ``idx`` of the batch (None: all).
    guarantees: limits that hold along the leg by construction (its interior need not be checked).
    ends_with_discharge: the last sample is an instantaneous discharge at the end stretch.
    stress_offset: ``stress_offset(points, idx) -> Pa`` at the same samples, the stress the state carries
    besides s(lam, D) (a rate-dependent film's viscoelastic branches); None: none.
    charge_held: no source holds the film's voltage along it: the circuit is open (the charge held, leakage
    aside) or draws the charge off (a discharge). A pressure-held state there is stable by the fixed-charge
    test (MODEL.md section 10), not the voltage-held one.
    screen: ``screen(points, idx) -> (stretch, displacement, its relative error bound, exact(rows, cols))``, the
    samples of ``path`` with displacements that may be estimates, for a check that needs them exactly only where
    its margin is close (``exact`` gives them at samples (rows, cols)); None: none (``path`` itself).
    """

    name: str
    start_stretch: np.ndarray
    start_displacement: np.ndarray
    end_stretch: np.ndarray
    end_displacement: np.ndarray
    mechanical_work_J: np.ndarray
    electrical_work_J: np.ndarray
    path: Callable | None = field(default=None, repr=False, compare=False)
    guarantees: frozenset = frozenset()
    ends_with_discharge: bool = False
    stress_offset: Callable | None = field(default=None, repr=False, compare=False)
    #: the same along 2 (a clamped lambda2); None: as ``stress_offset``
    transverse_offset: Callable | None = field(default=None, repr=False, compare=False)
    charge_held: bool = False
    screen: Callable | None = field(default=None, repr=False, compare=False)

    def sample(self, points: int = 200, idx=None):
        """The leg's path at ``points`` samples: (stretch, displacement), each (points or 1, designs)."""
        return self.path(points, idx)

    def sample_stress_offset(self, points: int = 200, idx=None):
        """The stress besides s(lam, D) at the samples of :meth:`sample` [Pa] (0.0 when there is none)."""
        return 0.0 if self.stress_offset is None else self.stress_offset(points, idx)

    def sample_transverse_offset(self, points: int = 200, idx=None):
        """The stress besides s2(lam, D) at the samples of :meth:`sample` [Pa]."""
        if self.transverse_offset is None:
            return self.sample_stress_offset(points, idx)
        return self.transverse_offset(points, idx)

    def take(self, idx) -> "Leg":
        """The leg of designs idx of the batch."""
        idx = np.atleast_1d(idx)

        def pick(x):
            x = np.asarray(x)
            return x[idx] if x.ndim else x

        path, offset, offset2, screen = self.path, self.stress_offset, self.transverse_offset, self.screen

        def sub(j):
            return idx if j is None else idx[np.atleast_1d(j)]

        return Leg(self.name, pick(self.start_stretch), pick(self.start_displacement), pick(self.end_stretch),
                   pick(self.end_displacement), pick(self.mechanical_work_J), pick(self.electrical_work_J),
                   lambda points, j: path(points, sub(j)), self.guarantees, self.ends_with_discharge,
                   None if offset is None else (lambda points, j: offset(points, sub(j))),
                   None if offset2 is None else (lambda points, j: offset2(points, sub(j))), self.charge_held,
                   None if screen is None else (lambda points, j: screen(points, sub(j))))


def _pick(x, idx):
    x = np.asarray(x, dtype=float)
    return x if idx is None or x.ndim == 0 else x[idx]


def _linear(a, b, points, idx):
    """Samples from a to b (per design), shape (points, designs); (1, designs) when a == b everywhere."""
    a, b = np.atleast_1d(_pick(a, idx)), np.atleast_1d(_pick(b, idx))
    if np.array_equal(a, b):
        return a[None, :] + 0.0 * b
    t = np.linspace(0.0, 1.0, points)[:, None]
    return a + (b - a) * t


def _arrays(*xs):
    return tuple(np.asarray(x, dtype=float) for x in xs)


def stretch_at_fixed_charge(name, membrane: Membrane, lam_start, lam_end, D) -> Leg:
    """Stretch or relax on open circuit (D fixed): no electrical work, W_mech + Maxwell term exact."""
    lam_start, lam_end, D = _arrays(lam_start, lam_end, D)
    V0 = membrane.volume_m3
    mech = V0 * (membrane.free_energy_density(lam_end, D) - membrane.free_energy_density(lam_start, D))
    zero = np.zeros_like(mech)
    D_s, D_e = D + 0.0 * lam_start, D + 0.0 * lam_end

    def path(points, idx):
        lam = _linear(lam_start, lam_end, points, idx)
        return lam, _linear(D_s, D_s, points, idx)

    return Leg(name, lam_start, D_s, lam_end, D_e, mech, zero, path,
               no_charge(membrane) if not np.any(D) else frozenset(), charge_held=True)


def charge_at_fixed_stretch(name, membrane: Membrane, lam, D_start, D_end) -> Leg:
    """Charge or discharge at fixed stretch: no mechanical work, E_leg = V0 (D1^2 - D0^2)/(2 eps a^2). A
    discharge (to no charge) is drawn off by the circuit, no source holds its voltage: ``charge_held``."""
    lam, D_start, D_end = _arrays(lam, D_start, D_end)
    elec = membrane.volume_m3 * membrane.charging_work(lam, D_start, D_end)

    def path(points, idx):
        if np.array_equal(D_start, D_end) or not membrane.loading.free:
            return _linear(lam, lam, points, idx), _linear(D_start, D_end, points, idx)
        m = membrane if idx is None else membrane.take(idx)  # (the batch's film remembers the widths)
        return _linear(lam, lam, points, idx), m.charging_path(_pick(lam, idx), _pick(D_start, idx),
                                                               _pick(D_end, idx), points)

    return Leg(name, lam, D_start, lam, D_end, np.zeros_like(elec), elec, path, charge_held=not np.any(D_end))


def stretch_at_fixed_voltage(name, membrane: Membrane, lam_start, lam_end, voltage_V) -> Leg:
    """Stretch or relax connected to a battery (phi fixed, D = k a^2, k = eps phi / L3), closed forms:
    mechanical ``V0 [dW - k^2 d(a^2) / (2 eps)]``, electrical ``V0 (phi / L3) k d(a^2)``; where lambda2 is
    free (a moves with D): electrical ``V0 (phi / L3) dD``, mechanical the change of F less it."""
    lam_start, lam_end, voltage_V = _arrays(lam_start, lam_end, voltage_V)
    eps, V0 = membrane.permittivity_F_per_m, membrane.volume_m3
    if membrane.loading.free:
        D0 = membrane.displacement_at_voltage(lam_start, voltage_V)
        D1 = membrane.displacement_at_voltage(lam_end, voltage_V)
        elec = V0 * voltage_V / membrane.L3_m * (D1 - D0)
        mech = V0 * (membrane.free_energy_density(lam_end, D1) - membrane.free_energy_density(lam_start, D0)) - elec

        def path(points, idx):
            lam = _linear(lam_start, lam_end, points, idx)
            sel = slice(None) if idx is None else np.atleast_1d(idx)
            return lam, membrane.take(sel).displacement_at_voltage(lam, _pick(voltage_V * np.ones_like(lam_start), idx))

        return Leg(name, lam_start, D0, lam_end, D1, mech, elec, path)
    k = eps * voltage_V / membrane.L3_m
    a0, a1 = membrane.areal_stretch(lam_start), membrane.areal_stretch(lam_end)
    d4 = a1 * a1 - a0 * a0
    mech = V0 * (membrane.strain_energy(lam_end) - membrane.strain_energy(lam_start) - k**2 * d4 / (2.0 * eps))
    elec = V0 * voltage_V / membrane.L3_m * k * d4

    def path(points, idx):
        lam = _linear(lam_start, lam_end, points, idx)
        sel = slice(None) if idx is None else np.atleast_1d(idx)
        a = membrane.loading.take(sel).areal_stretch(lam)
        return lam, np.atleast_1d(_pick(k * np.ones_like(lam_start), idx)) * a * a

    return Leg(name, lam_start, k * a0 * a0, lam_end, k * a1 * a1, mech, elec, path)


def stretch_at_fixed_true_field(name, membrane: Membrane, lam_start, lam_end, field_V_per_m) -> Leg:
    """Stretch or relax at a fixed true field E (D = eps a E), closed forms:
    mechanical ``V0 [dW - eps E^2 d(ln a)]``, electrical ``V0 eps E^2 d(ln a)`` (equal-biaxially
    ``ln a = 2 ln lam``); where lambda2 is free the electrical form holds as it is (D / a = eps E along the
    leg) and the mechanical work is the change of F less it."""
    lam_start, lam_end, field_V_per_m = _arrays(lam_start, lam_end, field_V_per_m)
    eps, V0 = membrane.permittivity_F_per_m, membrane.volume_m3
    if membrane.loading.free:
        D0 = membrane.displacement_at_true_field(lam_start, field_V_per_m)
        D1 = membrane.displacement_at_true_field(lam_end, field_V_per_m)
        a0, a1 = membrane.areal_stretch(lam_start, D0), membrane.areal_stretch(lam_end, D1)
        elec = V0 * eps * field_V_per_m**2 * (np.log(a1) - np.log(a0))
        mech = V0 * (membrane.free_energy_density(lam_end, D1) - membrane.free_energy_density(lam_start, D0)) - elec

        def path(points, idx):
            lam = _linear(lam_start, lam_end, points, idx)
            sel = slice(None) if idx is None else np.atleast_1d(idx)
            return lam, membrane.take(sel).displacement_at_true_field(
                lam, _pick(field_V_per_m * np.ones_like(lam_start), idx))

        return Leg(name, lam_start, D0, lam_end, D1, mech, elec, path)
    a0, a1 = membrane.areal_stretch(lam_start), membrane.areal_stretch(lam_end)
    dlog = np.log(a1) - np.log(a0)
    mech = V0 * (membrane.strain_energy(lam_end) - membrane.strain_energy(lam_start)
                 - eps * field_V_per_m**2 * dlog)
    elec = V0 * eps * field_V_per_m**2 * dlog
    k = eps * field_V_per_m * np.ones_like(lam_start + lam_end)

    def path(points, idx):
        lam = _linear(lam_start, lam_end, points, idx)
        sel = slice(None) if idx is None else np.atleast_1d(idx)
        return lam, np.atleast_1d(_pick(k, idx)) * membrane.loading.take(sel).areal_stretch(lam)

    return Leg(name, lam_start, eps * a0 * field_V_per_m, lam_end, eps * a1 * field_V_per_m, mech, elec, path)


@dataclass(frozen=True)
class BoundaryLimits:
    """The boundaries a relaxation must respect, per design.

    min_stress_Pa: loss of tension below it [Pa]; breakdown_safety: E <= E_B/S [-];
    output_voltage_V: the output battery [V], nan when there is none. What the core finds of them (whether
    every design has the same: ``limits.uniform_bounds``) is kept on the object, as a membrane keeps its film:
    make new bounds rather than change these arrays in place once they have been used.
    """

    min_stress_Pa: np.ndarray
    breakdown_safety: np.ndarray
    output_voltage_V: np.ndarray
    #: per design, under force control (None: not known; where lambda2 is free its instability depends on it)
    force_control: np.ndarray | None = None

    def take(self, idx):
        f = self.force_control
        sub = BoundaryLimits(self.min_stress_Pa[idx], self.breakdown_safety[idx], self.output_voltage_V[idx],
                             None if f is None else (f[idx] if np.ndim(f) else f))
        uniform = self.__dict__.get("_uniform")  # (``limits.uniform_bounds``: a subset of the same bounds has them)
        if uniform is not None and holds_designs(sub.min_stress_Pa, sub.breakdown_safety, sub.output_voltage_V):
            sub.__dict__["_uniform"] = uniform
        return sub

    @property
    def bounds(self) -> "BoundaryLimits":
        """Itself: a path along the lowest curve reads a spec's bounds (``pieces.lowest_curve_work``)."""
        return self


def _curves_sq(membrane: Membrane, bounds: BoundaryLimits, lam, only=None, widths=None, cache=None):
    """The open circuit's boundary curves D^2 [C^2/m^4], stacked on a new first axis (``CURVE_NAMES``);
    only: the rows to evaluate (the others inf); widths: a dict for the rows' lambda2 where it is free; cache:
    the material at lam where it is clamped (``limits.material_at``)."""
    return limits.curves_sq(membrane, bounds, lam, only=only, widths=widths, cache=cache)


def _curves_sq_derivative(membrane: Membrane, bounds: BoundaryLimits, lam, only=None, cache=None):
    return limits.curves_sq_derivative(membrane, bounds, lam, only=only, cache=cache)


def _where_used(uses, designs, evaluate, lam):
    """``evaluate(designs, lam, where)`` (a slope of one of the scan's curves) at the scan's nodes ``uses`` (nodes,
    len(designs)) alone, +inf at the others (what a test of d >= 0 passes), each on its own design's film;
    ``where``: the points' (node, design) positions in the scan's grid (None: the whole grid), to pick what the
    scan found there."""
    if uses.all():
        return evaluate(designs, lam, None)
    g, k = np.nonzero(uses)
    if not g.size:
        return np.full(uses.shape, np.inf)
    out = np.full(uses.shape, np.inf)
    out[g, k] = evaluate(designs[k], lam[g, k], (g, k))
    return out


#: the fewest designs per scan, on average, at which designs that share their scan evaluate its curves once (below
#: it the gathers of the shared columns cost about what they save)
SHARED_SCAN_MIN = 4


def _shared_scan(membrane: Membrane, bounds: BoundaryLimits, lam_top, lam_bottom):
    """(one design of each group, each design's group) of the designs whose relaxations scan the same curves at
    the same stretches: one film (``Membrane.one_film``) and the same top and bottom stretches, bounds, loading
    values and port (what the curves of a film read besides the stretch); None where the groups hold fewer than
    :data:`SHARED_SCAN_MIN` designs on average (or the film is not one)."""
    from dataclasses import fields

    n = lam_top.size
    if n < 2 * SHARED_SCAN_MIN or membrane.one_film() is None:
        return None
    if np.unique(lam_top).size * SHARED_SCAN_MIN > n:  # (too many tops to share: a sample's, say; a cheap look first)
        return None
    port = membrane.port
    values = [bounds.min_stress_Pa, bounds.breakdown_safety, bounds.output_voltage_V, bounds.force_control,
              *membrane.loading.parameters().values(), *(getattr(port, f.name) for f in fields(port))]
    columns = [lam_top, lam_bottom]
    for v in values:
        if v is None:
            continue
        v = np.asarray(v, dtype=float)
        if v.size not in (1, n) or v.ndim > 1:  # (not one value per design: no sharing)
            return None
        if v.size == n:
            columns.append(v.reshape(n))
    first, inverse = distinct(columns)
    return (first, inverse) if first.size * SHARED_SCAN_MIN <= n else None


@dataclass(frozen=True)
class Relaxation:
    """Result of :func:`relax_along_boundary` for a batch.

    d_prime_stretch [-], d_prime_displacement [C/m^2]: where the open-circuit relaxation ended;
    event: index into CURVE_NAMES, or -1 when the film relaxed to the bottom stretch;
    started_outside: the top state was already beyond a boundary (discharged at once);
    open_circuit: the leg top -> d' (charge held); boundary: the leg d' -> bottom, along
    the edge of the allowable region, ending with the discharge of what is left;
    """

    d_prime_stretch: np.ndarray
    d_prime_displacement: np.ndarray
    event: np.ndarray
    started_outside: np.ndarray
    open_circuit: Leg
    boundary: Leg


def relax_along_boundary(
    membrane: Membrane,
    bounds: BoundaryLimits,
    lam_top,
    D_top,
    lam_bottom,
    scan_points: int = DEFAULT_SCAN_POINTS,
    xtol: float = 1e-13,
    open_name: str = "c->d'",
    boundary_name: str = "d'->a",
    refine: bool = True,
) -> Relaxation:
    """Relax from (lam_top, D_top) to lam_bottom, holding charge until a boundary, then along the boundary.

    The path is ``D(lam)^2 = max(0, min(D_top^2, min over [lam, lam_top] of f))``, with ``f`` the lowest
    of the boundary curves (tension, breakdown / S, output voltage): charge is only ever drawn off,
    never put back. Its first corner below lam_top is d', the event that ended the open-circuit leg.

    Events are bracketed by a scan of ``scan_points`` stretches (they need not be monotonic: the
    first crossing is found), then each corner of the path is refined to ``xtol`` in stretch. Where the
    lowest curve comes down towards the held charge and turns back between the scan's nodes before any
    node crosses it (a local minimum of the scan: a limit, such as a breakdown fit that dips, may be
    crossed over a window narrower than the scan), the design is scanned again with ``REFINE`` times as
    many stretches (``refine``), so that such a window is not stepped over.

    Most designs meet one boundary and follow it, monotonically, to the bottom: those are
    settled with whole-array operations. The others (curves that cross, turn back or reach
    zero charge, or a top already beyond a boundary) walk the scan corner by corner. Which
    way a design goes depends on that design alone, so a batch gives each design the
    result it gets on its own.
    """
    n = np.size(lam_top)
    lam_top = np.asarray(lam_top, float).reshape(n)
    lam_bottom = np.asarray(lam_bottom, float).reshape(n)
    D_top = np.asarray(D_top, float).reshape(n)
    V0 = membrane.volume_m3 * np.ones(n)
    level = D_top**2

    G = scan_points
    frac = np.linspace(0.0, 1.0, G)[:, None]
    nodes = lam_top - (lam_top - lam_bottom) * frac  # (G, n), descending
    widths = {}  # (lambda2 on each curve where it is free: its slope below reads it)
    # designs that scan the same curves at the same stretches (a grid's designs that differ in their charge alone)
    # share one evaluation of them: scan[i] is design i's column of the curves evaluated at the nodes of `scanned`
    shared = _shared_scan(membrane, bounds, lam_top, lam_bottom)
    scanned, scan = (np.arange(n), None) if shared is None else shared
    m_scan, b_scan = (membrane, bounds) if scan is None else (membrane.take(scanned), bounds.take(scanned))
    # a clamped strip's two tensions and their slopes below, at the scan's nodes, from one evaluation of the material
    at_nodes = (limits.material_at(m_scan, nodes[:, scanned], True) if membrane.loading.clamped
                and not membrane.loading.free else None)
    raw = _curves_sq(m_scan, b_scan, nodes[:, scanned], widths=widths, cache=at_nodes)  # (curves, G, n)
    if scan is not None:
        raw = np.take(raw, scan, axis=2)
        widths = {k: np.take(v, scan, axis=1) for k, v in widths.items()}
    else:
        scan = scanned
    fmin = np.maximum(raw.min(axis=0), 0.0)  # (the lowest of the curves held at 0: no clipped copy of them all)

    started_outside = fmin[0] < level * (1.0 - limits.BOUNDARY_RTOL)
    below = fmin[1:] < level
    has_event = below.any(axis=0)
    k_d = first_true(below) + 1  # first scan node past the event
    dips = np.zeros(n, bool)
    if refine and G >= 3:
        # an interior local minimum of the margin above the held level, before the first node past it
        gap = fmin - level
        k = np.arange(1, G - 1)[:, None]
        local = (gap[1:-1] < gap[:-2]) & (gap[1:-1] <= gap[2:]) & (gap[1:-1] >= 0.0)
        first = np.where(has_event, k_d, G)
        dips = ~started_outside & np.any(local & (k < first[None, :]), axis=0)
    simple = ~started_outside

    # the open-circuit event: the lowest curve falls to the held level
    d_lam = lam_bottom.copy()
    event = np.full(n, -1)
    along = np.zeros(n, bool)  # relaxed along the lowest curve of several (settled below with whole arrays)
    crossing_row = np.full(n, -1)  # a simple path's second curve, from the stretch crossing_at down
    crossing_at = np.full(n, -np.inf)
    ev = np.flatnonzero(simple & has_event)
    if ev.size:
        hi, lo, lv = nodes[k_d[ev] - 1, ev], nodes[k_d[ev], ev], level[ev]

        whole = ev.size == n  # every design has an event: no need to take subsets while all are active

        def g(x, j):
            if whole and j.size == n:
                m, b = membrane, bounds
            else:
                m, b = membrane.take(ev[j]), bounds.take(ev[j])
            return np.maximum(_curves_sq(m, b, x), 0.0).min(axis=0) - lv[j]

        # the ends' gaps from the scan itself (the same evaluation at the same stretches): above the level at
        # the node before the event (held above 0, as the bracket needs), below it at the event's node
        tiny = np.finfo(float).tiny
        fb = np.maximum(fmin[k_d[ev] - 1, ev] - lv, tiny)
        t = find_root(g, lo, hi, fa=fmin[k_d[ev], ev] - lv, fb=fb, xtol=xtol)
        c_t = np.maximum(_curves_sq(membrane.take(ev), bounds.take(ev), t), 0.0)
        d_lam[ev] = t
        event[ev] = np.argmin(c_t, axis=0)

    # a top already beyond a limit: d' is the top, where the film is discharged onto the lowest curve at once
    low_top = np.argmin(np.maximum(raw[:, 0], 0.0), axis=0)
    outs = np.flatnonzero(started_outside & (np.take_along_axis(raw[:, 0], low_top[None], axis=0)[0] > 0.0))
    d_lam[outs], event[outs] = lam_top[outs], low_top[outs]
    cand = np.concatenate([ev, outs])  # the designs that may follow one curve (or two in turn) to the bottom
    if cand.size:
        k_first = np.concatenate([k_d[ev], np.zeros(outs.size, int)])  # the first node on the curve
        # simple: the event's curve stays lowest, positive and falling (as lam falls) to the bottom; or, where
        # the mode knows that it meets another curve below d' (a pure-shear strip's two tensions at lambda1 =
        # lambda2), the event's curve down to there and that one below it
        j = event[cand]
        after = np.arange(G)[:, None] >= k_first[None, :]
        j2, at = crossing_partner(membrane, cand, j, lam_bottom[cand], d_lam[cand])
        switch = (j2 >= 0) & (at > lam_bottom[cand]) & (at < d_lam[cand])
        j2, at = np.where(switch, j2, j), np.where(switch, at, -np.inf)
        followed = raw[j, :, cand].T  # (G, designs with an event): the curve followed, the other below a crossing
        sw = np.flatnonzero(switch)
        if sw.size:
            followed[:, sw] = np.where(nodes[:, cand[sw]] < at[sw][None, :], raw[j2[sw], :, cand[sw]].T, followed[:, sw])
        stays = np.all(~after | (np.maximum(followed, 0.0) <= fmin[:, cand]), axis=0)
        positive = np.all(~after | (followed >= 0.0), axis=0)
        ok = stays & positive
        if refine and G >= 3:
            # another curve that comes down towards the followed one and turns back at a node (a local minimum of
            # the gap to it; at the path's ends, a gap that falls towards them) may pass under it between the
            # nodes, over a window narrower than the scan: the scan intervals around each such node are scanned
            # finer, and a design whose followed curve is not the lowest there is relaxed again on a finer scan,
            # as a dip before the event is. (A window holding the crossing of two curves the mode knows is left
            # to the crossing's own finer scan below: the corner there is a minimum of every gap.)
            others = np.full(followed.shape, np.inf)
            absent = {k for k, c in enumerate(limits.CHARGE_LIMITS[:raw.shape[0]]) if not c.applies(membrane)}
            if np.isnan(bounds.output_voltage_V).all():
                absent.add(CURVE_OUTPUT)
            for row in sorted(set(range(raw.shape[0])) - absent):  # (the rows that are curves here, each as taken)
                mine = (j == row) | (j2 == row)
                if not mine.all():
                    theirs = np.maximum(np.take(raw[row], cand, axis=1), 0.0)
                    np.minimum(others, np.where(mine[None, :], np.inf, theirs), out=others)
                    del theirs
            gap = others - np.maximum(followed, 0.0)
            # before the path's first node: d' itself, where the followed curve is at the held level
            at_d = np.full(cand.size, -np.inf)  # (a top beyond a limit: d' is node 0, with nothing before it)
            if ev.size:  # (the curves that are absent are inf in c_t already)
                other_d = np.where(np.arange(c_t.shape[0])[:, None] == event[ev][None, :], np.inf, c_t)
                at_d[:ev.size] = other_d.min(axis=0) - level[ev]
            first_on = after & ~np.vstack([np.zeros((1, cand.size), bool), after[:-1]])  # the path's first node
            prev = np.where(first_on, at_d[None, :], np.vstack([np.full((1, cand.size), np.inf), gap[:-1]]))
            # interior nodes of the path (its last node is the bottom: a gap falling to it is no turn)
            lowest_here = (prev > gap) & (gap[np.minimum(np.arange(G) + 1, G - 1)] >= gap) & after & (gap >= 0.0)
            lowest_here &= np.isfinite(gap) & ok[None, :]
            lowest_here[-1] = False
            g_i, c_i = np.nonzero(lowest_here)
            if g_i.size:
                top = np.where(first_on[g_i, c_i], d_lam[cand[c_i]], nodes[np.maximum(g_i - 1, 0), cand[c_i]])
                low_end = nodes[np.minimum(g_i + 1, G - 1), cand[c_i]]
                crossing = at[c_i]
                keep = ~((crossing >= low_end) & (crossing <= top))
                g_i, c_i, top, low_end = g_i[keep], c_i[keep], top[keep], low_end[keep]
            if g_i.size:
                sel = cand[c_i]
                sub = top - (top - low_end) * np.linspace(0.0, 1.0, 2 * SUB_POINTS - 1)[:, None]
                c_sub = _curves_sq(membrane.take(sel), bounds.take(sel), sub)
                on = np.take_along_axis(c_sub, np.where(sub < at[c_i][None, :], j2[c_i], j[c_i])[None], axis=0)[0]
                lowest = np.maximum(c_sub, 0.0).min(axis=0)
                under = ~np.all(np.maximum(on, 0.0) <= lowest * (1.0 + limits.BOUNDARY_RTOL), axis=0)
                dips[sel[under]] = True
            del others, gap, prev, lowest_here, first_on  # (a chunk's largest arrays: freed before the slopes below)
        del followed
        # the lower of two crossing curves has a corner where they meet: a third curve may pass under it over a
        # window narrower than the scan, so the scan interval holding the crossing is scanned finer (as the
        # lowest-curve walk does), the crossing itself included
        turn = np.flatnonzero(ok & switch)
        if turn.size:
            sel = cand[turn]
            k = first_true(nodes[:, sel] < at[turn][None, :])  # the crossing lies in (node k, node k-1]
            sub = nodes[k - 1, sel] - (nodes[k - 1, sel] - nodes[k, sel]) * np.linspace(0.0, 1.0, SUB_POINTS)[:, None]
            sub = np.vstack([sub, at[turn][None, :]])
            c_sub = _curves_sq(membrane.take(sel), bounds.take(sel), sub)
            on = np.take_along_axis(c_sub, np.where(sub < at[turn][None, :], j2[turn], j[turn])[None], axis=0)[0]
            low = np.maximum(c_sub, 0.0).min(axis=0)
            ok[turn] = np.all((on >= 0.0) & (on <= low * (1.0 + limits.BOUNDARY_RTOL)), axis=0)
        falling = np.ones(cand.size, dtype=bool)  # (the output curve always falls)
        for curve_row in (CURVE_TENSION, CURVE_BREAKDOWN, CURVE_TRANSVERSE):
            on = np.flatnonzero(ok & ((j == curve_row) | (j2 == curve_row)))
            if on.size:
                uses = after[:, on]  # the nodes on this curve: after the first, and on the right side of a crossing
                if switch[on].any():
                    below = nodes[:, cand[on]] < at[on][None, :]
                    uses = uses & (np.where(below, j2[on][None, :], j[on][None, :]) == curve_row)
                sel, lam_n = cand[on], nodes[:, cand[on]]
                m_sel = membrane.take(sel)
                if curve_row in TENSION_CURVES and not m_sel.loading.free:
                    # (reading the curve's D^2 from the scan, and where lambda2 is clamped the material's
                    # derivatives from the scan's evaluation of it)
                    cache = None if at_nodes is None else limits.cache_take(at_nodes, scan[sel])
                    d = limits.CHARGE_LIMITS[curve_row].slope(m_sel, lam_n, bounds.take(sel), cache,
                                                              (np.take(raw[curve_row], sel, axis=1), None))
                else:
                    def slope(J, x, where, row=curve_row, sel=sel):
                        known = None
                        if row in widths:  # the curve's D^2 and lambda2 at the nodes, from the scan
                            known = tuple(np.take(v, sel, axis=1) if where is None else v[where[0], sel[where[1]]]
                                          for v in (raw[row], widths[row]))
                        return limits.CHARGE_LIMITS[row].slope(membrane.take(J), x, bounds.take(J), None, known)

                    # (where lambda2 is free a node costs a polish of its root; elsewhere a closed form on the grid)
                    d = _where_used(uses, sel, slope, lam_n) if m_sel.loading.free else slope(sel, lam_n, None)
                falling[on] &= np.all(~uses | (d >= 0.0), axis=0)
        simple[cand] = ok & falling
        crossing_row[cand], crossing_at[cand] = j2, at

        # along the lowest curve: it falls (as lam falls) from d' to the bottom, so the running minimum is the
        # lowest curve itself, however many curves take turns: a path along the lowest curve, its corners found
        # by a scan (a top beyond a limit that does not follow one curve takes the corner-by-corner walk)
        rest = np.flatnonzero(~simple[ev])  # (ev leads cand: its columns of `after` come first)
        if rest.size:
            sel = ev[rest]
            aft = after[:, rest]
            f = fmin[:, sel]
            prev = np.vstack([f[:1], f[:-1]])
            monotone = np.all(~aft | (f <= prev), axis=0)
            low_row = np.argmin(raw[:, :, sel], axis=0)
            d = _curves_sq_derivative(membrane.take(sel), bounds.take(sel), nodes[:, sel],
                                      only=set(np.unique(low_row).tolist()))  # the lowest rows' alone
            d_low = np.take_along_axis(d, low_row[None], axis=0)[0]
            rising = np.all(~aft | (d_low >= 0.0) | (f <= 0.0), axis=0)
            along[sel] = monotone & rising

    mode_top = np.full(n, FLAT)
    mech = np.zeros((2, n))
    elec = np.zeros((2, n))
    lowest = np.flatnonzero(along)
    if lowest.size:
        m, b = membrane.take(lowest), bounds.take(lowest)
        bottom, lam_d = lam_bottom[lowest], d_lam[lowest]
        mech[0, lowest], elec[0, lowest] = piece_work(m, b, mode_top[lowest], level[lowest], lam_top[lowest], lam_d)
        mech[1, lowest], elec[1, lowest] = lowest_curve_work(m, b, _curves_sq, lam_d, bottom, scan_points,
                                                             scan=(nodes[:, lowest], raw[:, :, lowest]))
        bottom_sq = np.maximum(_curves_sq(m, b, bottom), 0.0).min(axis=0)
        elec[1, lowest] += m.charging_work(bottom, np.sqrt(bottom_sq), 0.0)
    fast = np.flatnonzero(simple)
    if fast.size:
        m, b = membrane.take(fast), bounds.take(fast)
        lv, top, bottom, lam_d, e = level[fast], lam_top[fast], lam_bottom[fast], d_lam[fast], event[fast]
        mech[0, fast], elec[0, fast] = piece_work(m, b, mode_top[fast], lv, top, lam_d)
        on_curve = e >= 0
        mode_on = np.where(on_curve, e, FLAT)
        turning = crossing_at[fast] > bottom  # the path turns onto the curve it meets, at crossing_at
        turns = np.flatnonzero(turning)
        mid = np.where(turning, crossing_at[fast], bottom)
        mech[1, fast], elec[1, fast] = piece_work(m, b, mode_on, lv, lam_d, mid)
        if turns.size:
            w = piece_work(m.take(turns), b.take(turns), crossing_row[fast][turns], lv[turns], mid[turns],
                           bottom[turns])
            mech[1, fast[turns]] += w[0]
            elec[1, fast[turns]] += w[1]
        last = np.where(turning, crossing_row[fast], e)
        bottom_c = np.maximum(_curves_sq(m, b, bottom), 0.0)
        bottom_sq = np.where(on_curve, bottom_c[np.maximum(last, 0), np.arange(fast.size)], lv)
        elec[1, fast] += m.charging_work(bottom, np.sqrt(bottom_sq), 0.0)
        out_top = np.flatnonzero(started_outside[fast])  # discharged at the top onto the curve
        if out_top.size:
            elec[1, fast[out_top]] += m.take(out_top).charging_work(top[out_top], D_top[fast[out_top]],
                                                                     np.sqrt(fmin[0, fast[out_top]]))

    slow = np.flatnonzero(~simple & ~along)
    if slow.size:
        res = _relax_corner_by_corner(membrane.take(slow), bounds.take(slow), lam_top[slow], D_top[slow],
                                      lam_bottom[slow], nodes[:, slow], raw[:, :, slow], xtol)
        d_lam[slow], event[slow], started_outside[slow] = res[0], res[1], res[2]
        mech[:, slow], elec[:, slow] = res[3], res[4]

    again = np.flatnonzero(dips)
    if again.size:  # scanned again, finer: the result such a design gets on its own with the finer scan
        fine = relax_along_boundary(membrane.take(again), bounds.take(again), lam_top[again], D_top[again],
                                    lam_bottom[again], REFINE * scan_points, xtol, refine=False)
        d_lam[again], event[again], started_outside[again] = fine.d_prime_stretch, fine.event, fine.started_outside
        for k, leg in enumerate((fine.open_circuit, fine.boundary)):
            mech[k, again] = leg.mechanical_work_J / V0[again]
            elec[k, again] = leg.electrical_work_J / V0[again]

    # the curves each design's path along the edge reads: the one it follows (and the one it turns onto at a
    # crossing) where it was settled so, else all of them (their running minimum)
    reads = np.ones((raw.shape[0], n), bool)
    one_curve = fast[(event[fast] >= 0) & ~dips[fast]]
    if one_curve.size:
        reads[:, one_curve] = False
        reads[event[one_curve], one_curve] = True
        turned = one_curve[crossing_at[one_curve] > lam_bottom[one_curve]]
        reads[crossing_row[turned], turned] = True

    D_d = D_top.copy()  # d' holds the top's charge (open circuit), also when it is the top itself
    if membrane.loading.free:  # each leg's electrical work from F at its ends (see pieces.lowest_curve_work)
        F = membrane.free_energy_density
        F_d = F(d_lam, D_d)
        elec[0] = F_d - F(lam_top, D_top) - mech[0]
        elec[1] = F(lam_bottom, 0.0) - F_d - mech[1]

    def open_path(points, idx):
        return _linear(lam_top, d_lam, points, idx), _linear(D_d, D_d, points, idx)

    def boundary_leg_path(points, idx):
        sel = np.arange(n) if idx is None else np.atleast_1d(idx)
        lam, D = boundary_path(membrane.take(sel), bounds.take(sel), d_lam[sel], D_d[sel], lam_bottom[sel],
                               points=points - 1, reads=reads[:, sel])
        # what is left at the bottom is discharged there
        return np.vstack([lam, lam_bottom[sel]]), np.vstack([D, np.zeros(sel.size)])

    def boundary_leg_screen(points, idx):
        sel = np.arange(n) if idx is None else np.atleast_1d(idx)
        lam, D, error, exact = screened_boundary_path(membrane.take(sel), bounds.take(sel), d_lam[sel], D_d[sel],
                                                      lam_bottom[sel], points - 1, reads[:, sel])
        last = lam.shape[0]  # (the discharge at the bottom: no charge left, exactly)

        def exact_all(rows, cols):
            rows, cols = np.asarray(rows), np.asarray(cols)
            out = np.zeros(rows.shape)
            on = rows < last
            out[on] = exact(rows[on], cols[on])
            return out

        zero = np.zeros((1, sel.size))
        return np.vstack([lam, lam_bottom[sel]]), np.vstack([D, zero]), np.vstack([error, zero]), exact_all

    open_leg = Leg(open_name, lam_top, D_top, d_lam, D_d, V0 * mech[0], V0 * elec[0], open_path,
                   ON_OR_INSIDE_BOUNDARY, charge_held=True)
    # (a free width's path along one curve is screened: its instability is checked exactly where it is close)
    boundary_leg = Leg(boundary_name, d_lam, D_d, lam_bottom, np.zeros(n), V0 * mech[1], V0 * elec[1],
                       boundary_leg_path, ON_OR_INSIDE_BOUNDARY, ends_with_discharge=True,
                       screen=boundary_leg_screen if membrane.loading.free else None)
    return Relaxation(d_lam, D_d, event, started_outside, open_leg, boundary_leg)


def _relax_corner_by_corner(membrane: Membrane, bounds: BoundaryLimits, lam_top, D_top, lam_bottom,
                            nodes, raw, xtol: float):
    """The general relaxation: walk the scan intervals, refining every corner of the path.

    nodes (G, n) and raw (3, G, n): the scan stretches and the boundary curves D^2 on them.

    Returns (d_prime_stretch, event, started_outside, mech (2, n), elec (2, n), bottom_sq), works per
    unit reference volume.
    """
    n = np.size(lam_top)
    lam_top = np.asarray(lam_top, float).reshape(n)
    lam_bottom = np.asarray(lam_bottom, float).reshape(n)
    D_top = np.asarray(D_top, float).reshape(n)
    idx_all = np.arange(n)

    G = nodes.shape[0]
    dcurve = _curves_sq_derivative(membrane, bounds, nodes)
    curve = np.maximum(raw, 0.0)
    fmin = curve.min(axis=0)

    def sub(idx):
        return membrane.take(idx), bounds.take(idx)

    def curves_at(x, idx, clamp=True):
        m, b = sub(idx)
        c = _curves_sq(m, b, x)
        return np.maximum(c, 0.0) if clamp else c

    # --- state --------------------------------------------------------------
    mode = np.full(n, FLAT)
    level = D_top**2
    seg_start = lam_top.copy()
    mech = np.zeros((2, n))
    elec = np.zeros((2, n))
    leg = np.zeros(n, dtype=int)  # 0: open circuit (top -> d'), 1: boundary (d' -> bottom)
    d_lam = lam_bottom.copy()
    event = np.full(n, -1)
    started_outside = fmin[0] < level * (1.0 - limits.BOUNDARY_RTOL)

    # Top already beyond a boundary: d' is the top; discharge at once onto the lowest curve.
    if started_outside.any():
        s = started_outside
        d_lam[s] = lam_top[s]
        j = np.argmin(curve[:, 0, :], axis=0)
        event[s] = j[s]
        new_level = fmin[0]
        elec[1, s] += membrane.take(np.flatnonzero(s)).charging_work(lam_top[s], np.sqrt(level[s]), np.sqrt(new_level[s]))
        leg[s] = 1
        on_zero = s & (raw[j, 0, idx_all] <= 0.0)
        mode[s] = j[s]
        mode[on_zero] = FLAT
        level[s] = np.where(on_zero, 0.0, new_level)[s]

    def close_segments(sel, t):
        """Close the current piece of designs sel at stretch t, adding its work to their leg."""
        if sel.size == 0:
            return
        m, b = sub(sel)
        w_mech, w_elec = piece_work(m, b, mode[sel], level[sel], seg_start[sel], t)
        lg = leg[sel]
        np.add.at(mech, (lg, sel), w_mech)
        np.add.at(elec, (lg, sel), w_elec)
        seg_start[sel] = t

    # what may end a piece on a curve in interval k, whatever came before (the path's state enters through
    # its mode alone): another curve lower at the interval's bottom, the curve turning, a tension reaching 0
    rows = curve.shape[0]
    low_row = np.argmin(curve, axis=0)
    second = np.where(np.arange(rows)[:, None, None] == low_row[None], np.inf, curve).min(axis=0)
    lowest_other = np.where(np.arange(rows)[:, None, None] == low_row[None], second[None], curve.min(axis=0)[None])
    is_tension = np.isin(np.arange(rows), TENSION_CURVES)  # per row (np.isin costs 50 us a call: once here)
    may_end = (lowest_other < curve) | (dcurve < 0.0) | (is_tension[:, None, None] & (raw < 0.0))

    tiny = np.finfo(float).tiny
    for k in range(1, G):
        # an interval where no design's piece can end is passed at once (the search below finds nothing there)
        if not (((mode == FLAT) & (fmin[k] < level)).any()
                or ((mode >= 0) & may_end[np.maximum(mode, 0), k, idx_all]).any()):
            continue
        lo = nodes[k]
        cursor = nodes[k - 1].copy()
        pending = np.ones(n, dtype=bool)
        for _ in range(4):  # corners inside one scan interval, nearest first
            flat = pending & (mode == FLAT)
            on = pending & (mode >= 0)
            cand_t = np.full(n, -np.inf)
            cand_kind = np.zeros(n, dtype=int)  # 1 flat->curve, 2 crossing, 3 turning, 4 zero

            # flat -> curve: the lowest curve falls to the held level
            sel = np.flatnonzero(flat & (fmin[k] < level))
            if sel.size:
                lv = level[sel]

                def g(x, j, sel=sel, lv=lv):
                    return curves_at(x, sel[j]).min(axis=0) - lv[j]

                fb = np.maximum(g(cursor[sel], np.arange(sel.size)), tiny)
                t = find_root(g, lo[sel], cursor[sel], fb=fb, xtol=xtol)
                cand_t[sel], cand_kind[sel] = t, 1

            if on.any():
                i = np.where(on, mode, 0)
                cur_lo = curve[i, k, idx_all]
                others = np.where(np.arange(curve.shape[0])[:, None] == i[None, :], np.inf,
                                  curve[:, k, :]).min(axis=0)

                # crossing: another curve is lower at the bottom of the interval
                sel = np.flatnonzero(on & (others < cur_lo))
                if sel.size:
                    ii = i[sel]

                    def g(x, j, sel=sel, ii=ii):
                        c = curves_at(x, sel[j])
                        mine = c[ii[j], np.arange(j.size)]
                        c[ii[j], np.arange(j.size)] = np.inf
                        return mine - c.min(axis=0)

                    # where the mode knows where the followed curve meets the one lowest below it, and no
                    # third curve is lower there, the corner is there (a pure-shear strip's two tensions)
                    below_at_lo = np.where(np.arange(rows)[:, None] == ii[None, :], np.inf, curve[:, k, sel])
                    t, known = known_crossing(membrane, sel, ii, np.argmin(below_at_lo, axis=0), lo[sel], cursor[sel])
                    if known.any():
                        kn = np.flatnonzero(known)
                        c_kn = curves_at(t[kn], sel[kn])
                        mine = c_kn[ii[kn], np.arange(kn.size)]
                        c_kn[ii[kn], np.arange(kn.size)] = np.inf
                        known[kn] = np.abs(mine - c_kn.min(axis=0)) <= limits.BOUNDARY_RTOL * mine
                    search = np.flatnonzero(~known)
                    if search.size:
                        fb = np.minimum(g(cursor[sel[search]], search), -tiny)
                        t[search] = find_root(lambda x, j, search=search: g(x, search[j]), lo[sel[search]],
                                              cursor[sel[search]], fb=fb, xtol=xtol)
                    better = t > cand_t[sel]
                    cand_t[sel[better]], cand_kind[sel[better]] = t[better], 2

                # turning: the followed curve starts to rise as the stretch falls
                sel = np.flatnonzero(on & (dcurve[i, k, idx_all] < 0.0))
                if sel.size:
                    ii = i[sel]

                    def g(x, j, sel=sel, ii=ii):
                        m, b = sub(sel[j])
                        return _curves_sq_derivative(m, b, x)[ii[j], np.arange(j.size)]

                    fb = np.maximum(g(cursor[sel], np.arange(sel.size)), tiny)
                    t = find_root(g, lo[sel], cursor[sel], fb=fb, xtol=xtol)
                    better = t > cand_t[sel]
                    cand_t[sel[better]], cand_kind[sel[better]] = t[better], 3

                # zero: the tension curve reaches D = 0 (slack even when uncharged below it)
                sel = np.flatnonzero(on & is_tension[i] & (raw[i, k, idx_all] < 0.0))
                if sel.size:
                    ii = i[sel]

                    def g(x, j, sel=sel, ii=ii):
                        return curves_at(x, sel[j], clamp=False)[ii[j], np.arange(j.size)]

                    fb = np.maximum(g(cursor[sel], np.arange(sel.size)), tiny)
                    t = find_root(g, lo[sel], cursor[sel], fb=fb, xtol=xtol)
                    better = t > cand_t[sel]
                    cand_t[sel[better]], cand_kind[sel[better]] = t[better], 4

            moving = np.flatnonzero(cand_kind > 0)
            pending[:] = False
            if moving.size == 0:
                break
            t = np.clip(cand_t[moving], lo[moving], cursor[moving])
            kind = cand_kind[moving]
            close_segments(moving, t)

            c_t = curves_at(t, moving)
            new_mode = mode[moving].copy()
            new_level = level[moving].copy()
            # flat -> curve (the curve that reached the level); crossing -> the other curve at t
            k1 = kind == 1
            new_mode[k1] = np.argmin(c_t, axis=0)[k1]
            k2 = kind == 2
            if k2.any():
                masked = c_t.copy()
                masked[mode[moving], np.arange(moving.size)] = np.inf
                new_mode[k2] = np.argmin(masked, axis=0)[k2]
            k3 = kind == 3
            new_level[k3] = c_t[mode[moving], np.arange(moving.size)][k3]
            new_mode[k3] = FLAT
            k4 = kind == 4
            new_level[k4] = 0.0
            new_mode[k4] = FLAT

            first = k1 & (leg[moving] == 0)
            fm = moving[first]
            d_lam[fm] = t[first]
            event[fm] = new_mode[first]
            leg[fm] = 1

            mode[moving] = new_mode
            level[moving] = new_level
            cursor[moving] = t
            pending[moving] = True

    # close the last piece at the bottom, then discharge what is left there
    close_segments(idx_all, lam_bottom)
    bottom_c = np.maximum(_curves_sq(membrane, bounds, lam_bottom), 0.0)
    bottom_sq = np.where(mode == FLAT, level, bottom_c[np.maximum(mode, 0), idx_all])
    elec[1] += membrane.charging_work(lam_bottom, np.sqrt(bottom_sq), 0.0)

    return d_lam, event, started_outside, mech, elec, bottom_sq


def boundary_path(membrane: Membrane, bounds: BoundaryLimits, lam_top, D_top, lam_bottom, points=2001, reads=None):
    """The relaxation path sampled, for figures and checks.

    Returns (stretch, displacement) from lam_top down to lam_bottom, by the running minimum of
    the boundary curves on a grid of ``points`` stretches (the exact corners are in
    :func:`relax_along_boundary`): arrays of shape (points,) for scalar ends, (points, n) for a
    batch of n designs. reads: (curves, n), the curves each design's path is the running minimum of (the
    relaxation knows the one a path follows; default all).
    """
    lam_top, D_top, lam_bottom = _arrays(lam_top, D_top, lam_bottom)
    scalar = lam_top.ndim == 0 and D_top.ndim == 0 and lam_bottom.ndim == 0
    lam = _path_stretches(lam_top, lam_bottom, points)
    if reads is None or reads.all():
        f = np.maximum(_curves_sq(membrane, bounds, lam), 0.0).min(axis=0)
    else:
        f = np.full(lam.shape, np.inf)
        for row in np.flatnonzero(reads.any(axis=1)):
            J = np.flatnonzero(reads[row])
            every = J.size == reads.shape[1]
            c = limits.curve_sq(membrane if every else membrane.take(J), bounds if every else bounds.take(J),
                                lam if every else np.take(lam, J, axis=-1), int(row))
            f[:, J] = np.minimum(f[:, J], np.maximum(c, 0.0))
    path_sq = running_min(np.minimum(f, D_top**2))
    D = np.sqrt(path_sq)
    if scalar and lam.ndim > 1:
        lam, D = lam.reshape(points, -1)[:, 0], D.reshape(points, -1)[:, 0]
    return lam, D


def _path_stretches(lam_top, lam_bottom, points):
    """The stretches of a boundary path's ``points`` samples from lam_top down to lam_bottom, (points, ...) (the
    screened path's are the exact path's, value for value)."""
    t = np.linspace(0.0, 1.0, points).reshape((points,) + (1,) * np.ndim(lam_top + lam_bottom))
    return lam_top + (lam_bottom - lam_top) * t


def screened_boundary_path(membrane: Membrane, bounds: BoundaryLimits, lam_top, D_top, lam_bottom, points, reads):
    """:func:`boundary_path` of a batch (ends (n,)) for a check that needs its displacements exactly at a few
    samples only: (stretch, displacement, the displacement's relative error bound, ``exact(rows, cols)``, the
    displacements of :func:`boundary_path` at those samples). A design whose path reads one curve with a table (a
    free width's curve of one film: ``limits.curve_sq_estimate``) gets the table's estimates where they show the
    curve falling from each sample to the next by more than their error (the path is then the curve itself), the
    exact curve at its first sample and wherever the estimate says too little (at the bottom, where it reaches no
    charge: from there on the path holds none); every other design gets the exact path (error 0)."""
    lam_top, D_top, lam_bottom = _arrays(lam_top, D_top, lam_bottom)
    n = lam_top.size
    lam = _path_stretches(lam_top, lam_bottom, points)
    D = np.empty((points, n))
    error = np.zeros((points, n))
    found = np.ones((points, n), bool)  # the samples whose displacement is exact
    # (each design's exact samples are found in groups other than boundary_path's: the same values only where every
    # curve read is found alike in any part of the designs that read it)
    for row in np.flatnonzero(reads.any(axis=1)):
        G = np.flatnonzero(reads[row])
        whole = G.size == n
        if not limits.curve_found_alike(membrane if whole else membrane.take(G), bounds if whole else bounds.take(G),
                                        lam if whole else lam[:, G], int(row)):
            D = boundary_path(membrane, bounds, lam_top, D_top, lam_bottom, points, reads)[1]
            return lam, D, np.zeros((points, n)), lambda rows, cols: D[np.asarray(rows), np.asarray(cols)]
    row_of = np.argmax(reads, axis=0)
    single = reads.sum(axis=0) == 1
    screened = np.zeros(n, bool)
    for row in np.unique(row_of[single]):
        on_row = single & (row_of == row)
        J = np.flatnonzero(on_row)
        # most designs read the one curve: the whole batch is estimated then, its columns neither gathered nor
        # scattered (the others' estimates unused)
        every = 2 * J.size >= n
        if every:
            J = np.arange(n)
        m, b = (membrane, bounds) if every else (membrane.take(J), bounds.take(J))
        lam_J = lam if every else lam[:, J]
        est = limits.curve_sq_estimate(m, b, lam_J, int(row))
        if est is None:
            continue
        f, e = est
        with np.errstate(invalid="ignore", over="ignore"):
            lo = f * (1.0 - e)
        # exactly: the first sample, and those the estimate leaves open (no bound, or no charge within it)
        exact_here = ~(np.isfinite(e) & (e < 1e-3) & (lo > 0.0))
        exact_here[0] = True
        g, k = np.nonzero(exact_here)
        f[g, k] = np.maximum(limits.curve_sq(m.take(k), b.take(k), lam_J[g, k], int(row)), 0.0)
        e[g, k] = 0.0
        f[0] = np.minimum(f[0], D_top[J] ** 2)  # (the running minimum begins with the charge held)
        # from the first exact sample with no charge on, the path holds none
        empty = exact_here & (f <= 0.0)
        zero_from = np.where(empty.any(axis=0), first_true(empty), points)
        before = np.arange(points)[:, None] < zero_from[None, :]
        with np.errstate(invalid="ignore", over="ignore"):
            lo, hi = f * (1.0 - e), f * (1.0 + e)
            # each exact value below the one before it: the running minimum is the curve itself
            falls = np.all(~before[1:] | (hi[1:] < lo[:-1]), axis=0)
            D_J = np.where(before, np.sqrt(np.maximum(f, 0.0)), 0.0)
        error_J = np.where(before & (e > 0.0), 0.5 * e + e * e + 1e-15, 0.0)  # (a square root halves it)
        found_J = ~before | exact_here
        if every:  # (the designs of another curve keep what theirs gave them)
            D, error, found = (np.where(on_row, x, y) for x, y in ((D_J, D), (error_J, error), (found_J, found)))
        else:
            D[:, J], error[:, J], found[:, J] = D_J, error_J, found_J
        screened[J] = falls & on_row[J]
    rest = np.flatnonzero(~screened)  # (the exact path, as boundary_path has it)
    if rest.size:
        # (a leg of no length, relaxed to the bottom holding its charge: every sample the same state, found once)
        flat = lam_top[rest] == lam_bottom[rest]
        for part, samples in ((rest[~flat], points), (rest[flat], 1)):
            if part.size:
                every = part.size == n
                D[:, part] = boundary_path(membrane if every else membrane.take(part),
                                           bounds if every else bounds.take(part), lam_top[part], D_top[part],
                                           lam_bottom[part], samples, reads[:, part])[1]
        error[:, rest], found[:, rest] = 0.0, True

    def exact(rows, cols):
        """The path's displacements at samples (rows, cols) [C/m^2]: on a screened design's falling curve, the
        curve itself there."""
        rows, cols = np.asarray(rows), np.asarray(cols)
        out = D[rows, cols].copy()
        todo = ~found[rows, cols]
        for row in np.unique(row_of[cols[todo]]):
            k = np.flatnonzero(todo & (row_of[cols] == row))
            J = cols[k]
            out[k] = np.sqrt(np.maximum(limits.curve_sq(membrane.take(J), bounds.take(J), lam[rows[k], J],
                                                        int(row)), 0.0))
        return out

    return lam, D, error, exact
