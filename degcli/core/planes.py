"""Paths and limit curves mapped into the planes the figures draw (stress-stretch, voltage-charge).

The figures plot these arrays as they are: every state function is evaluated here, in the core.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import limits
from .limits import BREAKDOWN, INSTABILITY, OUTPUT_VOLTAGE, TENSION, TRANSVERSE_TENSION  # noqa: F401  (the curves' names)
from .membrane import Membrane


@dataclass(frozen=True)
class Curve:
    """A path of states (one design): stretch [-], displacement [C/m^2], nominal stress [Pa], charge [C],
    voltage [V]."""

    stretch: np.ndarray
    displacement: np.ndarray
    nominal_stress_Pa: np.ndarray
    charge_C: np.ndarray
    voltage_V: np.ndarray


def curve(membrane: Membrane, lam, D) -> Curve:
    """The states (lam, D) of one design in both planes."""
    lam, D = np.broadcast_arrays(np.asarray(lam, float), np.asarray(D, float))
    return Curve(lam, D, membrane.nominal_stress(lam, D) * np.ones_like(lam), membrane.charge(D) * np.ones_like(lam),
                 membrane.voltage(lam, D) * np.ones_like(lam))


def limit_curves(membrane: Membrane, spec, lam, instability: bool = False) -> dict[str, Curve]:
    """The boundary of each limit on the stretches lam (one design): breakdown (D_B / S), tension (D_T,
    0 where even the uncharged film is slack), transverse tension (a clamped lambda2), output voltage
    (when phi_out is set) and optionally the instability (EMI) boundary."""
    lam = np.asarray(lam, float)
    D = {
        limits.BREAKDOWN: np.sqrt(limits.breakdown_boundary_sq(membrane, lam, spec.breakdown_safety)),
        limits.TENSION: np.sqrt(np.maximum(limits.tension_boundary_sq(membrane, lam, spec.min_stress_Pa), 0.0)),
    }
    if membrane.loading.clamped:
        D[limits.TRANSVERSE_TENSION] = np.sqrt(np.maximum(
            limits.transverse_tension_boundary_sq(membrane, lam, spec.min_stress_Pa), 0.0))
    if not np.isnan(spec.phi_out_V).all():
        D[limits.OUTPUT_VOLTAGE] = membrane.displacement_at_voltage(lam, spec.phi_out_V)
    if instability:
        D[limits.INSTABILITY] = np.sqrt(np.maximum(limits.emi_boundary_sq(membrane, lam, spec.force_control), 0.0))
    return {k: curve(membrane, lam, v) for k, v in D.items()}


def allowable_edge(membrane: Membrane, spec, lam, force_control: bool = False) -> tuple[Curve, Curve]:
    """The edge of the allowable states on the stretches lam (one design): the largest allowable charge
    (``core.envelope.upper_edge_sq``; 0 where none is allowed, beyond the rupture stretch too) and the
    uncharged film."""
    from dataclasses import replace

    from .envelope import upper_edge_sq

    lam = np.asarray(lam, float)
    D = np.sqrt(upper_edge_sq(membrane, replace(spec, force_control=np.asarray(force_control)), lam))
    D = np.where(np.ravel(limits.rupture_ratio(membrane, lam, D) * np.ones_like(lam)) >= 1.0 - 1e-12, D, 0.0)
    return curve(membrane, lam, D), curve(membrane, lam, np.zeros_like(lam))


def stretch_limits(membrane: Membrane) -> tuple[float, float]:
    """(rupture stretch, largest stretch where the model is defined) of one design; inf when none."""
    return (float(np.ravel(membrane.rupture_stretch)[0]),
            float(np.ravel(membrane.loading.max_stretch(membrane.material))[0]))


def pressure_volume(membrane: Membrane, c: Curve) -> tuple[np.ndarray, np.ndarray]:
    """A path of a balloon or a diaphragm (one design) in the plane of its driver: (volume [m^3], pressure
    [Pa]), p = 2 V0 s / V'(lam) (``core.ports``)."""
    from .ports import pressure

    port = membrane.port
    return port.volume(c.stretch) * np.ones_like(c.stretch), pressure(port, c.stretch, c.nominal_stress_Pa)


def snap_point(membrane: Membrane) -> tuple[float, float, float] | None:
    """A balloon's or a diaphragm's zero-charge snap-through (one design) as (volume [m^3], pressure [Pa],
    stretch), or None (a sheet, or no limit point in the range searched)."""
    from .ports import snap_through

    if not membrane.port.pressure_driven:
        return None
    st = snap_through(membrane.port, membrane)
    if not np.isfinite(st.stretch):
        return None
    return float(np.ravel(membrane.port.volume(st.stretch))[0]), st.pressure_Pa, st.stretch
