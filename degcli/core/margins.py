"""How far a cycle is from failure: margins at its states and along its legs, the operating window
at lambda_m, and the free membrane's pull-in.

Every charge limit is compared as a ratio of displacements, so that all are on one scale:

    breakdown           E_B / (S E)   = D_B / (S D)
    tension             D_T / D       (s1 - s_min is reported too, in Pa)
    transverse tension  D_T2 / D      (a clamped lambda2: pure shear)
    instability         D_EMI / D
    rupture             lam_rupture / max(lambda1, lambda2)

A ratio above 1 is within the limit. The *slack* of a limit is its ratio minus 1; with no
charge, the tension slack is (s - s_min) / G (G: small-strain shear modulus) and the charge
limits are infinitely far. A state on a boundary (slack within ``-BOUNDARY_RTOL``) is within it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import limits
from .cycles.base import CycleResult
from .membrane import Membrane
from .roots import find_root, peak_and_fold

#: the limits of an equal-biaxial film's states (``limit_names`` gives a film's own)
LIMIT_NAMES = (limits.BREAKDOWN, limits.TENSION, limits.INSTABILITY, limits.RUPTURE)


def limit_names(membrane: Membrane | None = None) -> tuple[str, ...]:
    """The limits a state of this film is checked against (its loading mode's)."""
    return LIMIT_NAMES if membrane is None else limits.state_limit_names(membrane)


@dataclass(frozen=True)
class Margins:
    """Margins of states (arrays over the states given)."""

    stretch: np.ndarray
    breakdown_ratio: np.ndarray
    tension_ratio: np.ndarray
    tension_margin_Pa: np.ndarray
    emi_ratio: np.ndarray
    rupture_ratio: np.ndarray
    in_fit_range: np.ndarray
    slack: dict  # limit name -> slack array
    #: s2 - s_min [Pa] where lambda2 is clamped (None elsewhere)
    transverse_tension_margin_Pa: np.ndarray | None = None

    def binding(self, instability: bool) -> np.ndarray:
        """Per state, the limit with least slack among those that can fail the design (instability: whether it
        counts, ``limits.instability_counts``)."""
        names = [n for n in counted_limits(instability, self.slack) if n in self.slack]
        stack = np.stack([np.broadcast_to(self.slack[n], np.shape(self.stretch)) for n in names])
        return np.array(names, dtype=object)[np.argmin(stack, axis=0)]


def counted_limits(instability: bool, names=LIMIT_NAMES) -> list[str]:
    """The limits (of ``names``) that fail a design: instability only where it counts
    (``limits.instability_counts``: under force control, or where lambda2 is free)."""
    return [n for n in names if instability or n != limits.INSTABILITY]


def slacks(membrane: Membrane, lam, D, safety=1.0, min_stress_Pa=0.0, names=None,
           stress_offset_Pa=0.0, transverse_offset_Pa=None, force=None, charge_held=False, least=None,
           D_error=None, exact_D=None) -> dict:
    """Slack (ratio - 1) of each limit in ``names`` (default: the film's, :func:`limit_names`) at states
    (lam, D); arrays broadcast (a batch's design axis last). With no charge a tension slack is
    (s - s_min) / G. stress_offset_Pa: stress the states carry besides s(lam, D) (viscoelastic branches;
    transverse_offset_Pa the same along 2, default as along 1),
    added to the film's; force: per design, under force control (the instability of a free lambda2 depends
    on it); charge_held: states of an open circuit (a balloon's or a diaphragm's stability is then the
    fixed-charge one, ``limits.instability_ratio``; held at a voltage otherwise). least: the states are a leg's
    samples (points, designs) read by a verdict with this tolerance, so each slack need be exact only where it
    may be violated or the design's least (``limits.emi_ratio_least``). D_error, exact_D: D are estimates within
    this relative error, ``exact_D(rows, cols)`` gives them exactly at samples (``Leg.screen``): for a leg's
    instability alone, read with ``least``."""
    names = limit_names(membrane) if names is None else names
    if D_error is not None and (least is None or list(names) != [limits.INSTABILITY]
                                or (charge_held and membrane.port.pressure_driven)):
        raise ValueError("screened displacements are read for a leg's instability alone, with least=")
    lam = np.asarray(lam, float)
    D = np.abs(np.asarray(D, float))
    charged = (D > 0) | np.isnan(D)  # (nan: no state there, which the instability of a free width reports)
    safeD = np.where(charged, D, 1.0)
    out = {}
    if not charged.any():  # no charge: the charge limits are infinitely far (skip evaluating them), but a
        # pressure past its limit point snaps the uncharged film through, and a free width may be unstable uncharged
        far = (limits.BREAKDOWN,) if membrane.port.pressure_driven else (limits.BREAKDOWN, limits.INSTABILITY)
        inf = np.full(np.broadcast_shapes(lam.shape, D.shape), np.inf)
        if limits.INSTABILITY in names and membrane.loading.free_in_stability and not membrane.port.pressure_driven:
            out[limits.INSTABILITY] = np.where(limits.uncharged_emi_sq(membrane, lam, force) < 0, -1.0, inf)
            far = (limits.BREAKDOWN,)
        names = [x for x in names if x not in far and x not in out]
        out.update({x: inf for x in far})
    with np.errstate(divide="ignore", invalid="ignore"):
        if limits.BREAKDOWN in names:
            out[limits.BREAKDOWN] = limits.breakdown_ratio(membrane, lam, D, safety) - 1.0
        tensions = [x for x in (limits.TENSION, limits.TRANSVERSE_TENSION) if x in names]
        L = membrane.loading
        if L.free and tensions:  # lambda2 free: the tension curve on s2 = 0
            # each form only where it is asked for (the curve is a root search per stretch)
            uncharged = 0.0
            if not charged.all():
                uncharged = (L.stress(membrane.material, lam) + stress_offset_Pa - min_stress_Pa) / \
                    membrane.material.shear_modulus()
            if charged.any():
                t2 = limits.tension_boundary_sq(membrane, lam, min_stress_Pa - stress_offset_Pa)
                out[limits.TENSION] = np.where(charged, np.sqrt(np.maximum(t2, 0.0)) / safeD - 1.0, uncharged) + 0.0 * D
            else:
                out[limits.TENSION] = uncharged + 0.0 * D
            tensions = []
        if tensions:
            a = L.areal_stretch(lam)
            w1, w2 = (L.stresses(membrane.material, lam) if len(tensions) == 2 else
                      (L.stress(membrane.material, lam), None) if tensions[0] == limits.TENSION else
                      (None, L.transverse_stress(membrane.material, lam)))
        for name in tensions:
            if name == limits.TENSION:  # D_T^2 = eps a^2 l1 (W_1 - s_min): one evaluation, both forms
                s_free, arm = w1, lam
            else:  # D_T2^2 = eps a^2 l2 (W_2 - s_min)
                s_free, arm = w2, L.transverse(lam)[0]
            offset = stress_offset_Pa if name == limits.TENSION or transverse_offset_Pa is None else transverse_offset_Pa
            s_free = s_free + offset - min_stress_Pa
            uncharged = s_free / membrane.material.shear_modulus()
            if charged.any():
                t2 = membrane.permittivity_F_per_m * a * a * arm * s_free
                ratio = np.sqrt(np.maximum(t2, 0.0)) / safeD
                out[name] = np.where(charged, ratio - 1.0, uncharged)
            else:
                out[name] = uncharged + 0.0 * D
        if limits.INSTABILITY in names:
            if least is not None and not (charge_held and membrane.port.pressure_driven):
                out[limits.INSTABILITY] = limits.emi_ratio_least(membrane, lam, D, force, least, D_error, exact_D) - 1.0
            else:
                out[limits.INSTABILITY] = limits.instability_ratio(membrane, lam, D, force, charge_held) - 1.0
            if L.free_in_stability:  # no state at all (a voltage above the most the free width holds): beyond it
                out[limits.INSTABILITY] = np.where(np.isnan(D), -np.inf, out[limits.INSTABILITY])
        if limits.RUPTURE in names:
            out[limits.RUPTURE] = limits.rupture_ratio(membrane, lam, D) - 1.0 + 0.0 * D
    return out


def state_margins(membrane: Membrane, lam, D, safety=1.0, min_stress_Pa=0.0, stress_offset_Pa=0.0,
                  transverse_offset_Pa=None, force=None, charge_held=False) -> Margins:
    """Margins of states (lam, D): arrays of states of one design, or one state per design of a batch
    (stress_offset_Pa, force, charge_held: as :func:`slacks`; the instability ratio is then the one the
    states are held to)."""
    lam = np.asarray(lam, float)
    D = np.abs(np.asarray(D, float))
    charged = D > 0
    safeD = np.where(charged, D, 1.0)
    bd = limits.breakdown_ratio(membrane, lam, D, safety)
    sl = slacks(membrane, lam, D, safety, min_stress_Pa, stress_offset_Pa=stress_offset_Pa,
                transverse_offset_Pa=transverse_offset_Pa, force=force, charge_held=charge_held)
    if membrane.loading.free:
        tension_ratio = np.where(charged, sl[limits.TENSION] + 1.0, np.inf)
    else:
        t2 = limits.tension_boundary_sq(membrane, lam, min_stress_Pa - stress_offset_Pa)
        tension_ratio = np.where(charged, np.sqrt(np.maximum(t2, 0.0)) / safeD, np.inf)
    tension_margin = limits.tension_margin(membrane, lam, D, min_stress_Pa) + stress_offset_Pa
    emi = limits.instability_ratio(membrane, lam, D, force, charge_held)
    rup = limits.rupture_ratio(membrane, lam, D) * np.ones_like(lam)
    lo, hi = membrane.breakdown.stretch_range
    u = membrane.breakdown_stretch(lam, D)  # the stretch the breakdown fit is evaluated at
    in_range = (u >= lo * (1 - 1e-12)) & (u <= hi * (1 + 1e-12))
    transverse = None
    if membrane.loading.clamped:
        transverse = limits.transverse_tension_margin(membrane, lam, D, min_stress_Pa) + (
            stress_offset_Pa if transverse_offset_Pa is None else transverse_offset_Pa)
    return Margins(lam, bd, tension_ratio, tension_margin, emi, rup, in_range, sl, transverse)


def violated(slack) -> np.ndarray:
    return np.asarray(slack) < -limits.BOUNDARY_RTOL


@dataclass(frozen=True)
class Window:
    """The largest charge state c can take at lambda_m, before breakdown and before tension is lost."""

    phi_in_max_V: float
    charge_max_C: float
    binding: str
    phi_in_max_breakdown_V: float
    phi_in_max_tension_V: float
    phi_in_max_instability_V: float
    fraction_used: float
    phi_in_V: float
    charge_C: float
    #: before the clamped direction goes slack (pure shear; nan where lambda2 is free)
    phi_in_max_transverse_tension_V: float = np.nan
    #: the limits whose charge lies past the instability's where the width is free: the charge never reaches
    #: them (the strip runs away first), and their voltage is on the branch where it falls with the charge
    past_instability: tuple = ()


def operating_window(result: CycleResult, i: int = 0, force_control: bool | None = None) -> Window:
    """Seed section 3.1: how much charge can be loaded at lambda_m (design i); force_control: count
    instability (default: the design's own control). A cycle in time counts the stress its viscoelastic
    branches carry at c in the tension limits (the film is stiffer there than the infinitely slow one)."""
    one = np.array([i])
    m, spec = (result.state_film("c") if "c" in result.stretch else result.membrane).take(one), result.spec.take(one)
    if force_control is None:
        force_control = bool(np.ravel(spec.force_control)[0])
    lam = spec.lambda_m
    # in time, the film at c carries its branches' stress too: the window is that of the stress it has there
    offset = np.asarray(result.stress_offset_Pa("c", one) if "c" in result.stretch else 0.0, float)
    offset2 = np.asarray(result.transverse_offset_Pa("c", one) if "c" in result.stretch else 0.0, float)
    # each limit's D^2 as its curve has it (below 0 where even no charge is within it: that one binds)
    squares = {limits.BREAKDOWN: limits.breakdown_boundary_sq(m, lam, spec.breakdown_safety),
               limits.TENSION: limits.tension_boundary_sq(m, lam, spec.min_stress_Pa - offset)}
    if m.loading.clamped:
        squares[limits.TRANSVERSE_TENSION] = limits.transverse_tension_boundary_sq(m, lam, spec.min_stress_Pa - offset2)
    emi_sq = limits.emi_boundary_sq(m, lam, force_control)
    if force_control or m.loading.free_in_stability:
        squares[limits.INSTABILITY] = emi_sq
    candidates = {k: np.sqrt(np.maximum(v, 0.0)) for k, v in squares.items()}
    D_E = np.sqrt(np.maximum(emi_sq, 0.0))
    binding = min(squares, key=lambda k: float(np.ravel(squares[k])[0]))
    D_max = candidates[binding]

    def volts(D):
        return float(m.voltage(lam, D)[0])

    phi_max = volts(D_max)
    phi_in = float(np.ravel(spec.phi_in_V)[0])
    charge = float(m.charge(m.displacement_at_voltage(lam, phi_in))[0])
    transverse = candidates.get(limits.TRANSVERSE_TENSION)
    past = ()
    if m.loading.free_in_stability and np.isfinite(D_E[0]):
        past = tuple(k for k, v in candidates.items() if k != limits.INSTABILITY and float(v[0]) > float(D_E[0]))
    return Window(phi_max, float(m.charge(D_max)[0]), binding, volts(candidates[limits.BREAKDOWN]),
                  volts(candidates[limits.TENSION]), volts(D_E),
                  phi_in / phi_max if phi_max > 0 else np.inf, phi_in, charge,
                  np.nan if transverse is None else volts(transverse), past)


@dataclass(frozen=True)
class PullIn:
    """The membrane under voltage control and a dead load along 1 (nominal stress s_P, on both in-plane
    directions of an equal-biaxial film; 0: free):
    the voltage peak (pull-in) and, for stiffening films, the minimum after it (the lower fold, where the
    film snaps through). start_stretch: where the load alone holds the uncharged film. nan where the
    curve has none in the range searched."""

    stretch: float
    voltage_V: float
    snap_stretch: float
    snap_voltage_V: float
    dead_stress_Pa: float = 0.0
    start_stretch: float = 1.0
    #: a balloon or a diaphragm: the pressure held instead of a dead load [Pa] (nan for a sheet)
    pressure_Pa: float = np.nan


def loaded_membrane_voltage(membrane: Membrane, lam, dead_stress_Pa=0.0):
    """Voltage of the membrane in equilibrium at stretch lam under a dead load of nominal stress s_P
    (Zhao & Suo 2007): s1 = W_1 - eps (phi/L3)^2 a^2 / lam = s_P, so phi = L3 sqrt((W_1 - s_P) lam / (eps a^2))
    [V] (equal-biaxially L3 sqrt((s_mech - s_P) / (eps lam^3))); nan where W_1 < s_P (the load alone
    stretches the film further)."""
    lam = np.asarray(lam, dtype=float)
    if membrane.loading.free:  # on s2 = 0 too: the charge where s1 = s_P (inf: none, nan: the load alone is more)
        d2 = limits.tension_boundary_sq(membrane, lam, dead_stress_Pa)
        with np.errstate(invalid="ignore"):
            return np.where(d2 >= 0, membrane.voltage(lam, np.sqrt(np.maximum(d2, 0.0))), np.nan)
    s = membrane.loading.stress(membrane.material, lam) - dead_stress_Pa
    a = membrane.areal_stretch(lam)
    with np.errstate(invalid="ignore"):
        return np.where(s >= 0, membrane.L3_m * np.sqrt(np.maximum(s, 0.0) * lam / (membrane.permittivity_F_per_m
                                                                                  * a * a)), np.nan)


def free_membrane_voltage(membrane: Membrane, lam):
    """Voltage along the free membrane's tension curve, phi = L3 sqrt(s_mech / (eps lam^3)) [V]."""
    return loaded_membrane_voltage(membrane, lam, 0.0)


def pull_in(membrane: Membrane, lam_max: float | None = None, scan_points: int = 400,
            dead_stress_Pa: float = 0.0) -> PullIn:
    """Stationary points of the voltage-stretch curve under a dead load s_P (one design; 0: free).

    d/dlam ((W_1 - s_P) lam / a^2) = 0, i.e. lam W_1' + (W_1 - s_P)(1 - 2 lam a'/a) = 0 (equal-biaxially
    lam s_mech' = 3 (s_mech - s_P); with s_P = 0 exactly the EMI criterion D^2 = eps lam^6 s_mech' / 3 on
    the tension curve). The curve starts where W_1 = s_P.
    """
    m = membrane
    L = m.loading
    top = float(np.ravel(L.max_stretch(m.material))[0])
    hi = min(lam_max or 20.0, 0.999 * top if np.isfinite(top) else np.inf)
    s_P = float(dead_stress_Pa)

    def excess(x, idx=None):
        return L.stress(m.material, np.asarray(x, float)) - s_P

    start = 1.0
    at_one = float(np.ravel(excess(1.0))[0])
    if at_one < 0.0:  # the load stretches the film: it rests above 1
        grid = np.linspace(1.0, hi, scan_points)
        up = np.flatnonzero((excess(grid)[:-1] < 0) & (excess(grid)[1:] >= 0))
        if not up.size:
            return PullIn(np.nan, np.nan, np.nan, np.nan, s_P, np.nan)
        start = float(find_root(excess, [grid[up[0]]], [grid[up[0] + 1]])[0])
    elif at_one > 1e-12 * abs(float(np.ravel(m.material.shear_modulus())[0])):
        # the film carries more than the load at 1 already (a pure-shear strip's clamped width pulls on it): it
        # rests below 1, where its stress falls to the load
        hi_b = 1.0
        for _ in range(60):
            lo_b = 0.9 * hi_b
            if float(np.ravel(excess(lo_b))[0]) < 0.0:
                start = float(find_root(excess, [lo_b], [hi_b])[0])
                break
            hi_b = lo_b
        else:
            return PullIn(np.nan, np.nan, np.nan, np.nan, s_P, np.nan)
    lam = np.linspace(start * (1.0 + 1e-6), hi, scan_points)

    def h(x, idx=None):
        x = np.asarray(x, float)
        if L.free:  # the voltage's slope, by a central difference (the strip's width moves with the charge)
            step = 1e-6 * x
            return (loaded_membrane_voltage(m, x + step, s_P) - loaded_membrane_voltage(m, x - step, s_P)) / step
        a, da, _ = L.areal(x)
        return x * L.stress_derivative(m.material, x) + excess(x) * (1.0 - 2.0 * x * da / a)

    out = peak_and_fold(h, lam, lambda x: loaded_membrane_voltage(m, x, s_P))
    return PullIn(*out, s_P, start)


def pressure_stress(membrane: Membrane, lam, pressure_Pa):
    """The nominal stress [Pa] a held pressure asks of a balloon's or a diaphragm's film at stretch lam:
    s = p V'(lam) / (2 V0) (``core.ports``; inf where no pressure holds it, the flat diaphragm)."""
    port = membrane.port
    return float(pressure_Pa) * port.volume_derivative(lam) / (2.0 * port.reference_volume_m3)


def pressure_pull_in(membrane: Membrane, pressure_Pa: float, lam_max: float | None = None,
                     scan_points: int = 2000) -> PullIn:
    """A balloon or a diaphragm under a held pressure and voltage control (one design): the voltage along
    its equilibrium p(lam, D) = P, phi = L3 sqrt((s_mech - s_P(lam)) lam / (eps a^2)) with s_P =
    :func:`pressure_stress`, from where the pressure alone holds the uncharged film; pull-in at its local
    maximum, the lower fold at the minimum after it (stationary points of the scan, refined on a central
    difference of phi)."""
    m, L = membrane, membrane.loading
    P = float(pressure_Pa)
    top = float(np.ravel(L.max_stretch(m.material))[0])
    flat = float(np.ravel(m.port.flat_stretch())[0])
    hi = min(lam_max or 10.0 * flat, 0.999 * top if np.isfinite(top) else np.inf)
    grid = np.geomspace(flat * (1.0 + 1e-9), hi, scan_points)

    def excess(x, idx=None):
        x = np.asarray(x, float)
        with np.errstate(invalid="ignore"):
            return L.stress(m.material, x) - pressure_stress(m, x, P)

    e = excess(grid)
    up = np.flatnonzero((e[:-1] < 0) & (e[1:] >= 0)) if P > 0 else np.array([0])
    none = PullIn(np.nan, np.nan, np.nan, np.nan, 0.0, np.nan, P)
    if not up.size:
        return none  # more than the uncharged film holds (beyond the snap-through): no state
    start = grid[0] if P <= 0 else float(find_root(excess, [grid[up[0]]], [grid[up[0] + 1]])[0])

    def phi(x):
        x = np.asarray(x, float)
        return loaded_membrane_voltage(m, x, pressure_stress(m, x, P))

    def slope(x, idx=None):
        x = np.asarray(x, float)
        step = 1e-7 * x
        return (phi(x + step) - phi(x - step)) / (2.0 * step)

    grid = np.geomspace(start * (1.0 + 1e-6), hi, scan_points)
    out = peak_and_fold(slope, grid, phi)
    if np.isnan(out[0]) and float(np.ravel(slope(grid[:1]))[0]) < 0:
        # the voltage falls from the start (a prestretched diaphragm under no pressure, flat): the start is its peak
        out[0], out[1] = float(start), float(np.ravel(phi(np.array([start])))[0])
    return PullIn(*out, 0.0, start, P)


def pull_in_curve(membrane: Membrane, p: PullIn, points: int = 400):
    """The voltage-stretch curve of a :func:`pull_in` analysis (one design), from where the load alone
    holds the film to past the fold: (stretch, voltage [V]) arrays."""
    top = float(np.ravel(membrane.loading.max_stretch(membrane.material))[0])
    start = p.start_stretch if np.isfinite(p.start_stretch) else 1.0
    ends = [x for x in (p.snap_stretch, p.stretch) if np.isfinite(x)]
    hi = 1.5 * max(ends) if ends else 3.0 * start
    hi = min(hi, 0.999 * top) if np.isfinite(top) else hi
    lam = np.linspace(start, max(hi, start * 1.01), points)
    load = p.dead_stress_Pa if np.isnan(p.pressure_Pa) else pressure_stress(membrane, lam, p.pressure_Pa)
    phi = loaded_membrane_voltage(membrane, lam, load)
    phi[0] = 0.0  # the load alone holds the film there (rounding may put the root a hair below)
    return lam, phi


def breakdown_voltage(membrane: Membrane, lam, safety=1.0):
    """The voltage at which the film at stretch lam breaks down (its true field E_B / safety) [V]:
    phi_B = (E_B / S) L3 / a, with a = lambda1 lambda2 the areal stretch (where lambda2 is free, a of the
    charge on the breakdown curve)."""
    lam = np.asarray(lam, float)
    if membrane.loading.free:  # the voltage at the charge of the breakdown curve on s2 = 0
        D_B = np.sqrt(np.maximum(limits.breakdown_boundary_sq(membrane, lam, safety), 0.0))
        return membrane.voltage(lam, D_B)
    return membrane.breakdown_field(lam) / safety * membrane.L3_m / membrane.areal_stretch(lam)
