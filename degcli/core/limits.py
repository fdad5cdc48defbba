"""Limits of the allowable states, as curves in the (stretch, displacement) plane.

Each boundary is given as the *square* of the nominal displacement, ``D_X(lam)**2``
[C^2/m^4], with its derivative in stretch: squares are smooth where the
boundaries themselves have square-root points (``D_T`` at the slack stretch).

- loss of tension     s >= s_min      D_T^2 = eps lam^5 (s_mech - s_min)   (may be < 0: slack even uncharged)
- breakdown           E <= E_B / S    D_B^2 = (eps lam^2 E_B / S)^2
- output voltage      phi <= phi_out  D_V^2 = (eps lam^4 phi_out / L3)^2
- instability (EMI)   D^2 < eps lam^6 s_mech' / 3   (voltage control only)
- rupture             lam <= lam_rupture
"""

from __future__ import annotations

import numpy as np

from .membrane import Membrane

TENSION = "tension"
BREAKDOWN = "breakdown"
OUTPUT_VOLTAGE = "output_voltage"
INSTABILITY = "instability"
RUPTURE = "rupture"
FIT_RANGE = "breakdown_fit_range"

#: Relative tolerance under which a state on a boundary counts as on it, not past it.
BOUNDARY_RTOL = 1e-9


def tension_boundary_sq(membrane: Membrane, lam, min_stress_Pa=0.0):
    """D_T(lam)^2 = eps lam^5 (s_mech(lam) - s_min) [C^2/m^4]."""
    lam = np.asarray(lam, dtype=float)
    return membrane.permittivity_F_per_m * lam**5 * (membrane.material.stress(lam) - min_stress_Pa)


def tension_boundary_sq_derivative(membrane: Membrane, lam, min_stress_Pa=0.0):
    """d(D_T^2)/dlam [C^2/m^4]."""
    lam = np.asarray(lam, dtype=float)
    m = membrane.material
    return membrane.permittivity_F_per_m * (
        5.0 * lam**4 * (m.stress(lam) - min_stress_Pa) + lam**5 * m.stress_derivative(lam)
    )


def breakdown_boundary_sq(membrane: Membrane, lam, safety=1.0):
    """D_B(lam)^2 / S^2 = (eps lam^2 E_B(lam) / S)^2 [C^2/m^4]."""
    lam = np.asarray(lam, dtype=float)
    return (membrane.permittivity_F_per_m * lam**2 * membrane.breakdown.field(lam) / safety) ** 2


def breakdown_boundary_sq_derivative(membrane: Membrane, lam, safety=1.0):
    """d(D_B^2 / S^2)/dlam [C^2/m^4]."""
    lam = np.asarray(lam, dtype=float)
    eb = membrane.breakdown.field(lam)
    deb = membrane.breakdown.derivative(lam)
    k = (membrane.permittivity_F_per_m / safety) ** 2
    return k * (4.0 * lam**3 * eb**2 + 2.0 * lam**4 * eb * deb)


def output_voltage_boundary_sq(membrane: Membrane, lam, output_voltage_V):
    """D_V(lam)^2 = (eps lam^4 phi_out / L3)^2 [C^2/m^4]; inf where phi_out is nan (unset)."""
    lam = np.asarray(lam, dtype=float)
    d = membrane.displacement_at_voltage(lam, output_voltage_V)
    return np.where(np.isnan(d), np.inf, d**2)


def output_voltage_boundary_sq_derivative(membrane: Membrane, lam, output_voltage_V):
    """d(D_V^2)/dlam [C^2/m^4] (0 where phi_out is unset)."""
    lam = np.asarray(lam, dtype=float)
    k = membrane.permittivity_F_per_m * output_voltage_V / membrane.L3_m
    return np.where(np.isnan(k), 0.0, 8.0 * k**2 * lam**7)


def emi_boundary_sq(membrane: Membrane, lam):
    """D_EMI(lam)^2 = eps lam^6 s_mech'(lam) / 3 [C^2/m^4]: stable under voltage control below it."""
    lam = np.asarray(lam, dtype=float)
    return membrane.permittivity_F_per_m * lam**6 * membrane.material.stress_derivative(lam) / 3.0


def breakdown_stress(membrane: Membrane, lam, safety=1.0):
    """The breakdown boundary in the stress-stretch plane, s_B = s_mech - eps (E_B/S)^2 / lam [Pa] (seed eq. 20)."""
    lam = np.asarray(lam, dtype=float)
    eb = membrane.breakdown.field(lam) / safety
    return membrane.material.stress(lam) - membrane.permittivity_F_per_m * eb**2 / lam


# --- margins of a state (arrays broadcast) ------------------------------------------------


def breakdown_ratio(membrane: Membrane, lam, D, safety=1.0):
    """E_B(lam) / (safety * E): above 1 within the limit, inf with no charge [-]."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    E = np.abs(membrane.true_field(lam, D))
    with np.errstate(divide="ignore"):
        return np.where(E > 0, membrane.breakdown.field(lam) / (safety * np.where(E > 0, E, 1.0)), np.inf)


def tension_margin(membrane: Membrane, lam, D, min_stress_Pa=0.0):
    """s - s_min [Pa]: non-negative within the limit."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    return membrane.nominal_stress(lam, D) - min_stress_Pa


def emi_ratio(membrane: Membrane, lam, D):
    """D_EMI(lam) / D: above 1 stable under voltage control, inf with no charge, 0 where s_mech' <= 0 [-]."""
    lam, D = np.asarray(lam, dtype=float), np.asarray(D, dtype=float)
    d2 = emi_boundary_sq(membrane, lam)
    D = np.abs(D)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(D > 0, np.sqrt(np.maximum(d2, 0.0)) / np.where(D > 0, D, 1.0), np.inf)


def rupture_ratio(membrane: Membrane, lam):
    """lam_rupture / lam: above 1 within the limit, inf when the material gives none [-]."""
    lam = np.asarray(lam, dtype=float)
    return membrane.rupture_stretch / lam
