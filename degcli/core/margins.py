"""How far a cycle is from failure: margins at its states and along its legs, the operating window
at lambda_m, and the free membrane's pull-in.

Every charge limit is compared as a ratio of displacements, so that all are on one scale:

    breakdown    E_B / (S E)   = D_B / (S D)
    tension      D_T / D       (s - s_min is reported too, in Pa)
    instability  D_EMI / D
    rupture      lam_rupture / lam

A ratio above 1 is within the limit. The *slack* of a limit is its ratio minus 1; with no
charge, the tension slack is (s - s_min) / G (G: small-strain shear modulus) and the charge
limits are infinitely far. A state on a boundary (slack within ``-BOUNDARY_RTOL``) is within it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import limits
from .cycle import CycleResult, sample_legs
from .membrane import Membrane
from .roots import find_root

LIMIT_NAMES = (limits.BREAKDOWN, limits.TENSION, limits.INSTABILITY, limits.RUPTURE)
LEG_KEYS = {"a->b": "a_b", "b->c": "b_c", "c->d'": "c_d_prime", "d'->a": "d_prime_a"}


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

    def binding(self, force_control: bool) -> np.ndarray:
        """Per state, the limit with least slack among those that can fail the design."""
        names = [n for n in LIMIT_NAMES if force_control or n != limits.INSTABILITY]
        stack = np.stack([self.slack[n] for n in names])
        return np.array(names, dtype=object)[np.argmin(stack, axis=0)]


def state_margins(membrane: Membrane, lam, D, safety=1.0, min_stress_Pa=0.0) -> Margins:
    """Margins of states (lam, D) of one design (arrays of states)."""
    lam = np.asarray(lam, float)
    D = np.abs(np.asarray(D, float))
    charged = D > 0
    safeD = np.where(charged, D, 1.0)
    bd = limits.breakdown_ratio(membrane, lam, D, safety)
    t2 = limits.tension_boundary_sq(membrane, lam, min_stress_Pa)
    tension_ratio = np.where(charged, np.sqrt(np.maximum(t2, 0.0)) / safeD, np.inf)
    tension_margin = limits.tension_margin(membrane, lam, D, min_stress_Pa)
    emi = limits.emi_ratio(membrane, lam, D)
    rup = limits.rupture_ratio(membrane, lam) * np.ones_like(lam)
    lo, hi = membrane.breakdown.stretch_range
    in_range = (lam >= lo * (1 - 1e-12)) & (lam <= hi * (1 + 1e-12))
    G = float(np.ravel(membrane.material.shear_modulus())[0])
    slack = {
        limits.BREAKDOWN: bd - 1.0,
        limits.TENSION: np.where(charged, tension_ratio - 1.0, tension_margin / G),
        limits.INSTABILITY: emi - 1.0,
        limits.RUPTURE: rup - 1.0,
    }
    return Margins(lam, bd, tension_ratio, tension_margin, emi, rup, in_range, slack)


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


def operating_window(result: CycleResult, i: int = 0, force_control: bool = False) -> Window:
    """Seed section 3.1: how much charge can be loaded at lambda_m (design i)."""
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    lam = spec.lambda_m
    D_B = np.sqrt(limits.breakdown_boundary_sq(m, lam, spec.breakdown_safety))
    D_T = np.sqrt(np.maximum(limits.tension_boundary_sq(m, lam, spec.min_stress_Pa), 0.0))
    D_E = np.sqrt(np.maximum(limits.emi_boundary_sq(m, lam), 0.0))
    candidates = {limits.BREAKDOWN: D_B, limits.TENSION: D_T}
    if force_control:
        candidates[limits.INSTABILITY] = D_E
    binding = min(candidates, key=lambda k: float(candidates[k][0]))
    D_max = candidates[binding]

    def volts(D):
        return float(m.voltage(lam, D)[0])

    phi_max = volts(D_max)
    return Window(phi_max, float(m.charge(D_max)[0]), binding, volts(D_B), volts(D_T), volts(D_E),
                  float(spec.phi_in_V[0]) / phi_max if phi_max > 0 else np.inf)


@dataclass(frozen=True)
class PullIn:
    """Free membrane (s = 0) under voltage control: the voltage peak and, for stiffening films, the
    minimum after it (snap-through). nan where the curve has none in the range searched."""

    stretch: float
    voltage_V: float
    snap_stretch: float
    snap_voltage_V: float


def free_membrane_voltage(membrane: Membrane, lam):
    """Voltage along the free membrane's tension curve, phi = L3 sqrt(s_mech / (eps lam^3)) [V]."""
    s = np.maximum(membrane.material.stress(lam), 0.0)
    return membrane.L3_m * np.sqrt(s / (membrane.permittivity_F_per_m * lam**3))


def pull_in(membrane: Membrane, lam_max: float | None = None, scan_points: int = 400) -> PullIn:
    """Stationary points of the free membrane's voltage-stretch curve (one design).

    d/dlam (s_mech / lam^3) = 0, i.e. lam s_mech' = 3 s_mech: exactly the EMI criterion
    D^2 = eps lam^6 s_mech' / 3 on the tension curve.
    """
    m = membrane
    top = float(np.ravel(m.material.max_stretch())[0])
    hi = min(lam_max or 20.0, 0.999 * top if np.isfinite(top) else np.inf)
    lam = np.linspace(1.0 + 1e-6, hi, scan_points)

    def h(x, idx=None):
        x = np.asarray(x, float)
        return x * m.material.stress_derivative(x) - 3.0 * m.material.stress(x)

    hv = h(lam)
    out = [np.nan, np.nan, np.nan, np.nan]
    peak = np.flatnonzero((hv[:-1] > 0) & (hv[1:] <= 0))
    if peak.size:
        k = peak[0]
        lp = float(find_root(h, [lam[k]], [lam[k + 1]])[0])
        out[0], out[1] = lp, float(free_membrane_voltage(m, lp)[0])
        after = np.flatnonzero((hv[:-1] < 0) & (hv[1:] >= 0) & (np.arange(hv.size - 1) > k))
        if after.size:
            j = after[0]
            ls = float(find_root(h, [lam[j]], [lam[j + 1]])[0])
            out[2], out[3] = ls, float(free_membrane_voltage(m, ls)[0])
    return PullIn(*out)


@dataclass(frozen=True)
class LegWorst:
    """The worst margins along a leg, and the stretch where the binding one occurs."""

    worst: Margins
    at_stretch: float
    binding: str


def leg_worst(result: CycleResult, i: int = 0, force_control: bool = False,
              samples: dict | None = None) -> dict[str, LegWorst]:
    """For each leg of design i, the worst value of every margin along it.

    samples: the legs sampled by :func:`sample_legs`, when already computed.
    """
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    out = {}
    for name, (lam, D) in (samples if samples is not None else sample_legs(result, i)).items():
        if name == "d'->a":
            lam, D = lam[:-1], D[:-1]  # the last sample is the discharge at a (state a itself)
        mg = state_margins(m, lam, D, spec.breakdown_safety, spec.min_stress_Pa)
        names = [n for n in LIMIT_NAMES if force_control or n != limits.INSTABILITY]
        slack_min = {n: float(np.min(mg.slack[n])) for n in LIMIT_NAMES}
        binding = min(names, key=lambda n: slack_min[n])
        k = int(np.argmin(mg.slack[binding]))
        worst = Margins(
            stretch=np.array(lam[k]),
            breakdown_ratio=np.min(mg.breakdown_ratio), tension_ratio=np.min(mg.tension_ratio),
            tension_margin_Pa=np.min(mg.tension_margin_Pa), emi_ratio=np.min(mg.emi_ratio),
            rupture_ratio=np.min(mg.rupture_ratio), in_fit_range=np.all(mg.in_fit_range),
            slack={n: np.array(v) for n, v in slack_min.items()},
        )
        out[name] = LegWorst(worst, float(lam[k]), binding)
    return out


def ideal_violations(result: CycleResult, i: int = 0) -> list[str]:
    """The limits that the seed's ideal state d (c relaxed to lambda_min at fixed charge) violates."""
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    lam, D = result.stretch["d_ideal"][one], result.displacement["d_ideal"][one]
    mg = state_margins(m, lam, D, spec.breakdown_safety, spec.min_stress_Pa)
    out = [n for n in (limits.TENSION, limits.BREAKDOWN) if violated(mg.slack[n][0])]
    phi_out = float(spec.phi_out_V[0])
    if not np.isnan(phi_out) and float(m.voltage(lam, D)[0]) > phi_out * (1.0 + limits.BOUNDARY_RTOL):
        out.append(limits.OUTPUT_VOLTAGE)
    if violated(mg.slack[limits.RUPTURE][0]):
        out.append(limits.RUPTURE)
    return out


def violations(result: CycleResult, i: int = 0, force_control: bool = False,
               legs: dict[str, LegWorst] | None = None, samples: dict | None = None) -> list[str]:
    """Every limit the cycle violates, in the order the cycle meets them, as sentences.

    legs, samples: :func:`leg_worst` and :func:`sample_legs` of this design, when already computed.
    """
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    found: list[str] = []
    seen = set()
    names = [n for n in LIMIT_NAMES if force_control or n != limits.INSTABILITY]
    states = {"a": "a", "b": "b", "c": "c", "d_prime": "d'"}
    samples = samples if samples is not None else sample_legs(result, i)
    legs = legs if legs is not None else leg_worst(result, i, force_control, samples=samples)
    order = [("state", "a"), ("leg", "a->b"), ("state", "b"), ("leg", "b->c"), ("state", "c"),
             ("leg", "c->d'"), ("state", "d_prime"), ("leg", "d'->a")]
    for kind, key in order:
        if kind == "state":
            mg = state_margins(m, result.stretch[key][one], result.displacement[key][one],
                               spec.breakdown_safety, spec.min_stress_Pa)
            for n in names:
                if violated(mg.slack[n][0]) and n not in seen:
                    seen.add(n)
                    found.append(f"{n} at {states[key]} (stretch {float(mg.stretch[0]):.4g})")
        else:
            lw = legs[key]
            for n in names:
                if violated(lw.worst.slack[n]) and n not in seen:
                    seen.add(n)
                    lam, D = samples[key]
                    sl = state_margins(m, lam, D, spec.breakdown_safety, spec.min_stress_Pa)
                    k = int(np.argmax(violated(sl.slack[n])))  # samples run in the leg's direction
                    q = float(m.charge(D[k])[0]) * 1e6
                    found.append(f"{n} along {key} (from stretch {float(lam[k]):.4g}, Q = {q:.4g} uC)")
    return found
