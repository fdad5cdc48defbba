"""Plain-data views of results (SI floats), shared by the tables, the JSON output and the tests."""

from __future__ import annotations

import math

import numpy as np

from ..core.cycle import STATE_NAMES, CycleResult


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
        "ideal_violations": result.ideal_violations()[i],
        "warnings": fit_range_warnings(result, i),
        "figures": list(figures or []),
    }
