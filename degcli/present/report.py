"""Plain-data views of results (SI floats), shared by the tables, the JSON output and the tests."""

from __future__ import annotations

import math

import numpy as np

from ..core.cycle import STATE_NAMES, CycleResult, sample_legs
from ..core.margins import ideal_violations


def _f(x, i=0) -> float:
    return float(np.ravel(x)[i])


def state_rows(result: CycleResult, i: int = 0) -> dict[str, dict[str, float]]:
    """Per state: stretch, charge, voltage, stress, true and breakdown field (SI)."""
    return {
        s: {
            "stretch": _f(result.stretch[s], i),
            "charge_C": _f(result.charge_C(s), i),
            "voltage_V": _f(result.voltage_V(s), i),
            "nominal_stress_Pa": _f(result.nominal_stress_Pa(s), i),
            "true_field_V_per_m": _f(result.true_field_V_per_m(s), i),
            "breakdown_field_V_per_m": _f(result.breakdown_field_V_per_m(s), i),
        }
        for s in STATE_NAMES
    }


def energy_rows(result: CycleResult, i: int = 0) -> dict[str, float]:
    """Energy per cycle [J], keys as in ``deg cycle run --json``."""
    return {
        "stretch_work": _f(result.stretch_work_J, i),
        "charging_stored": _f(result.charging_stored_J, i),
        "charging_from_source": _f(result.charging_from_source_J, i),
        "relax_work_c_to_d": _f(result.relax_work_c_to_d_J, i),
        "mechanical_work_d_to_a": _f(result.mechanical_work_d_to_a_J, i),
        "electrical_out_d_to_a": _f(result.electrical_out_d_to_a_J, i),
        "harvested": _f(result.harvested_J, i),
        "harvested_ideal": _f(result.harvested_ideal_J, i),
    }


def fit_range_warnings(result: CycleResult, i: int = 0) -> list[str]:
    """Warnings when the cycle visits stretches outside the breakdown fit's range."""
    lo, hi = result.membrane.breakdown.stretch_range
    visited_lo, visited_hi = _f(result.spec.lambda_min, i), _f(result.spec.lambda_m, i)
    out = []
    if visited_hi > hi * (1 + 1e-12) or visited_lo < lo * (1 - 1e-12):
        out.append(
            f"the cycle visits stretches [{visited_lo:g}, {visited_hi:g}] but the breakdown fit holds only "
            f"over [{lo:g}, {hi:g}]: breakdown margins outside it are extrapolated")
    return out


def cycle_document(result: CycleResult, config_name: str, material_name: str,
                   figures: list[str] | None = None, i: int = 0) -> dict:
    """The JSON document of ``deg cycle run --json`` for design i of a result."""
    per_g = _f(result.harvested_J_per_g, i)
    return {
        "config": config_name,
        "material": material_name,
        "states": state_rows(result, i),
        "d_prime_event": str(result.event_names()[i]),
        "infeasible": bool(np.ravel(result.started_outside)[i]),
        "energy_J": energy_rows(result, i),
        "energy_density": {
            "J_per_m3": _f(result.harvested_J_per_m3, i),
            "J_per_g": None if math.isnan(per_g) else per_g,
        },
        "harvest_to_stretch_work": _f(result.harvest_to_stretch_work, i),
        "balance_residual": _f(result.balance_residual, i),
        "ideal_violations": ideal_violations(result, i),
        "warnings": fit_range_warnings(result, i),
        "figures": list(figures or []),
    }


def json_value(x):
    """A JSON value: strings and booleans as they are, numbers as floats (the first element of an
    array); null for infinite or undefined numbers (no charge, no rupture stretch, no density)."""
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    x = float(np.ravel(x)[0]) if np.ndim(x) else float(x)
    return x if math.isfinite(x) else None


def _margin_row(mg, binding, i=0) -> dict:
    def pick(a):
        return np.ravel(a)[i] if np.ndim(a) else a

    return {
        "breakdown_ratio": json_value(pick(mg.breakdown_ratio)),
        "tension_margin_Pa": json_value(pick(mg.tension_margin_Pa)),
        "emi_ratio": json_value(pick(mg.emi_ratio)),
        "rupture_ratio": json_value(pick(mg.rupture_ratio)),
        "in_fit_range": bool(pick(mg.in_fit_range)),
        "binding": str(binding),
        "slack": {k: json_value(pick(v)) for k, v in mg.slack.items()},
    }


def limits_document(result: CycleResult, config_name: str, force_control: bool, i: int = 0,
                    figures: list[str] | None = None) -> dict:
    """The JSON document of ``deg limits --json`` (SI units; null = infinite)."""
    from ..core import margins

    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    states = {}
    for s in ("a", "b", "c", "d_prime"):
        mg = margins.state_margins(m, result.stretch[s][one], result.displacement[s][one],
                                   spec.breakdown_safety, spec.min_stress_Pa)
        row = _margin_row(mg, mg.binding(force_control)[0])
        row["stretch"] = _f(result.stretch[s], i)
        states[s] = row
    samples = sample_legs(result, i)
    worst = margins.leg_worst(result, i, force_control, samples=samples)
    legs = {margins.LEG_KEYS[name]: {"worst": _margin_row(lw.worst, lw.binding), "at_stretch": lw.at_stretch}
            for name, lw in worst.items()}
    w = margins.operating_window(result, i, force_control)
    p = margins.pull_in(m)
    viol = margins.violations(result, i, force_control, legs=worst, samples=samples)
    return {
        "config": config_name,
        "mechanical_control": "force" if force_control else "stretch",
        "d_prime_event": str(result.event_names()[i]),
        "states": states,
        "legs": legs,
        "window": {"phi_in_max_V": w.phi_in_max_V, "charge_max_C": w.charge_max_C, "binding": w.binding,
                   "phi_in_max_breakdown_V": w.phi_in_max_breakdown_V,
                   "phi_in_max_tension_V": w.phi_in_max_tension_V,
                   "phi_in_max_instability_V": w.phi_in_max_instability_V,
                   "phi_in_V": _f(result.spec.phi_in_V, i), "charge_C": _f(result.charge_C("c"), i),
                   "fraction_used": w.fraction_used},
        "pull_in": {"stretch": json_value(p.stretch), "voltage_V": json_value(p.voltage_V),
                    "snap_stretch": json_value(p.snap_stretch), "snap_voltage_V": json_value(p.snap_voltage_V)},
        "violations": viol,
        "within_limits": not viol,
        "warnings": fit_range_warnings(result, i),
        "figures": list(figures or []),
    }
