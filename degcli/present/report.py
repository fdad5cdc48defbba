"""Plain-data views of results (SI floats), shared by the tables, the JSON output and the tests.

Every JSON document goes through :func:`dumps`: non-finite numbers become null, and the encoder
refuses NaN and Infinity, so the output parses with a strict parser.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..core.cycles import CycleResult


def _f(x, i=0) -> float:
    return float(np.ravel(x)[i])


def json_value(x):
    """A JSON value: strings and booleans as they are, numbers as floats (the first element of an
    array); null for infinite or undefined numbers (no charge, no rupture stretch, no density)."""
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    x = float(np.ravel(x)[0]) if np.ndim(x) else float(x)
    return x if math.isfinite(x) else None


def _strict(v):
    if isinstance(v, dict):
        return {k: _strict(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_strict(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def dumps(doc, indent: int | None = 2) -> str:
    """A JSON document as text: null for every non-finite number, never NaN or Infinity."""
    return json.dumps(_strict(doc), indent=indent, allow_nan=False)


def state_rows(result: CycleResult, i: int = 0) -> dict[str, dict[str, float]]:
    """Per state (the cycle's, then its reference states): stretch, charge, voltage, stress, true and
    breakdown field (SI)."""
    return {
        s.key: {
            "stretch": _f(result.stretch[s.key], i),
            "charge_C": _f(result.charge_C(s.key), i),
            "voltage_V": _f(result.voltage_V(s.key), i),
            "nominal_stress_Pa": _f(result.nominal_stress_Pa(s.key), i),
            "true_field_V_per_m": _f(result.true_field_V_per_m(s.key), i),
            "breakdown_field_V_per_m": _f(result.breakdown_field_V_per_m(s.key), i),
            "transverse_stretch": _f(result.transverse_stretch(s.key), i),
            "thickness_stretch": _f(result.thickness_stretch(s.key), i),
            "transverse_stress_Pa": _f(result.transverse_stress_Pa(s.key), i),
            **port_state_rows(result, s.key, i),
        }
        for s in result.all_states()
    }


def port_state_rows(result: CycleResult, key: str, i: int = 0) -> dict:
    """A balloon's or a diaphragm's state: its pressure and volume (a diaphragm's cap height too); nothing
    for a sheet."""
    port = result.membrane.port
    if not port.pressure_driven:
        return {}
    lam = _f(result.stretch[key], i)
    out = {"pressure_Pa": _f(result.pressure_Pa(key), i), "volume_m3": _f(result.volume_m3(key), i)}
    if hasattr(port, "cap_height"):
        out["cap_height_m"] = _f(port.cap_height(lam), i)
    return out


def geometry_rows(result: CycleResult, i: int = 0) -> dict:
    """A balloon's or a diaphragm's kind, its design values and oint p dV (nothing for a sheet: its
    documents keep their keys)."""
    port = result.membrane.port
    if not port.pressure_driven:
        return {}
    values = {"radius_m": _f(port.radius_m, i), **({"prestretch": _f(port.prestretch, i)}
                                                    if hasattr(port, "prestretch") else {})}
    return {"geometry": {"kind": port.name, **values}, "pressure_volume_work_J": _f(result.pressure_volume_work_J, i)}


def loading_rows(result: CycleResult, i: int = 0) -> dict:
    """The loading mode of design i: its name, and its design values (pure shear: the transverse stretch)."""
    L = result.membrane.loading
    return {"loading": L.name, **{k: _f(v, i) for k, v in L.parameters().items()}}


def rate_rows(result: CycleResult, i: int = 0) -> dict:
    """The keys of a cycle run at a frequency (none for an infinitely slow one): frequency, average power,
    efficiency (net electrical out / net mechanical in), and the first cycle from a relaxed, uncharged
    film with the same energy keys (an elastic film's first cycle is its every cycle)."""
    f = _f(result.frequency_Hz, i)
    if not np.isfinite(f):
        return {}
    first = getattr(result, "first_cycle", None) or result
    out = {"frequency_Hz": f, "period_s": 1.0 / f, "power_W": json_value(_f(result.power_W, i)),
           "efficiency": json_value(_f(result.efficiency, i))}
    steady = getattr(result, "cycles_to_steady", None)  # an elastic film is at its steady state at once
    out["cycles_to_steady_state"] = 0.0 if steady is None else float(steady[i])
    out["first_cycle"] = {"energy_J": energy_rows(first, i), "power_W": json_value(_f(first.power_W, i)),
                          "efficiency": json_value(_f(first.efficiency, i)),
                          "balance_residual": _f(first.balance_residual, i)}
    return out


def energy_rows(result: CycleResult, i: int = 0) -> dict[str, float]:
    """Energy per cycle [J], keys as in ``deg cycle run --json`` (a cycle run at a frequency: with the
    energy dissipated, zero in an elastic, insulating film)."""
    out = {k: _f(v, i) for k, (_, v) in result.energy_items().items()}
    if np.isfinite(_f(result.frequency_Hz, i)):
        out.setdefault("dissipated_viscous", _f(result.dissipated_viscous_J, i))
        out.setdefault("dissipated_leakage", _f(result.dissipated_leakage_J, i))
    return out


def leg_rows(result: CycleResult, i: int = 0) -> list[dict]:
    """Each leg: name, start and end state, work done on the film [J]."""
    out = []
    for k, leg in enumerate(result.legs):
        a, b = result.leg_ends(k)
        out.append({"name": leg.name, "start": a.key, "end": b.key,
                    "mechanical_work_J": _f(leg.mechanical_work_J, i), "electrical_work_J": _f(leg.electrical_work_J, i)})
    return out


def fit_range_warnings(result: CycleResult, i: int = 0) -> list[str]:
    """Warnings when the cycle visits stretches outside the breakdown fit's range (at the stretch the fit is
    evaluated at, sqrt(lambda1 lambda2): lambda itself equal-biaxially)."""
    m = result.membrane
    lo, hi = m.breakdown.stretch_range
    visited = [_f(result.state_film(s.key).breakdown_stretch(result.stretch[s.key], result.displacement[s.key]), i)
               for s in result.states]
    visited_lo, visited_hi = min(visited), max(visited)
    what = "stretches" if m.loading.symmetric else "breakdown stretches sqrt(lambda1 lambda2)"
    out = []
    if visited_hi > hi * (1 + 1e-12) or visited_lo < lo * (1 - 1e-12):
        out.append(
            f"the cycle visits {what} [{visited_lo:g}, {visited_hi:g}] but the breakdown fit holds only "
            f"over [{lo:g}, {hi:g}]: breakdown margins outside it are extrapolated")
    return out


def violation_rows(viol) -> list[dict]:
    """Violations as plain data."""
    return [{"limit": v.limit, "kind": v.kind, "where": v.where, "stretch": v.stretch, "charge_C": v.charge_C,
             "slack": v.slack} for v in viol]


def reference_violations(result: CycleResult, i: int = 0) -> dict[str, list[str]]:
    """The limits each reference state (the seed's ideal d) violates, by state key."""
    from ..core.verdict import state_violations

    return {s.key: state_violations(result, s.key, i) for s in result.reference_states}


def reference_violation_rows(result: CycleResult, i: int = 0) -> dict:
    """Document keys of the reference states' violations: ``d_ideal`` -> ``ideal_violations``."""
    return {f"{key.partition('_')[2] or key}_violations": v for key, v in reference_violations(result, i).items()}


def peak_rows(result: CycleResult, i: int = 0) -> dict:
    """The cycle's highest voltage and true field, each with the leg and the stretch where it is reached."""
    out = {}
    for key, (values, legs, stretches) in result.peaks().items():
        name = key.removesuffix("_V").removesuffix("_V_per_m")
        out[key] = json_value(values[i])
        out[f"{name}_leg"] = result.legs[int(legs[i])].name if legs[i] >= 0 else None  # (not known: a state is not there)
        out[f"{name}_stretch"] = json_value(stretches[i])
    return out


def cycle_document(result: CycleResult, config_name: str, material_name: str,
                   figures: list[str] | None = None, i: int = 0, warnings=()) -> dict:
    """The JSON document of ``deg cycle run --json`` for design i of a result; warnings: the design's own
    (inputs its shape does not use), listed before the computed ones."""
    from ..core.verdict import verdict

    viol = verdict(result.take(np.array([i]))).violations(0)
    return {
        "config": config_name,
        "material": material_name,
        "shape": result.shape,
        **loading_rows(result, i),
        **geometry_rows(result, i),
        "states": state_rows(result, i),
        "legs": leg_rows(result, i),
        **result.document_extras(i),
        **reference_violation_rows(result, i),
        "energy_J": energy_rows(result, i),
        **rate_rows(result, i),
        "energy_density": {
            "J_per_m3": json_value(_f(result.harvested_J_per_m3, i)),
            "J_per_g": json_value(_f(result.harvested_J_per_g, i)),
        },
        "envelope_J": json_value(_f(result.envelope_J, i)),
        **envelope_fraction_rows(result, viol, i),
        "peak": peak_rows(result, i),
        "balance_residual": _f(result.balance_residual, i),
        "within_limits": not viol,
        "violations": [violation_text(v) for v in viol],
        "violation_details": violation_rows(viol),
        "warnings": list(warnings) + fit_range_warnings(result, i) + resolution_warnings(result, i),
        "figures": list(figures or []),
    }


#: the energy-balance residual beyond which a cycle's energies are said to be unresolved
UNRESOLVED_RESIDUAL = 1e-6


def resolution_warnings(result: CycleResult, i: int = 0) -> list[str]:
    """A cycle whose energy balance does not close (a cycle in time whose steps do not resolve a fast
    leakage): said, with how uncertain its energies are."""
    r = _f(result.balance_residual, i)
    if not (abs(r) > UNRESOLVED_RESIDUAL):
        return []
    text = (f"the cycle is not resolved: its energy balance closes only to {abs(r):.2g} (relative), so its "
            "energies are uncertain by about that much")
    lk = result.membrane.leakage
    if lk is not None:
        tau = float(np.ravel(result.membrane.permittivity_F_per_m / lk.sigma_0_S_per_m * np.ones(result.size))[i])
        text += (f"; the film's charge relaxation time eps/sigma_0 = {tau:.2g} s is short against the steps "
                 "in time (the film leaks its charge almost at once)")
    return [text]


def envelope_fraction_rows(result: CycleResult, viol, i: int = 0) -> dict:
    """The fraction of the envelope a cycle converts, only for a cycle within its limits: a cycle that leaves
    them converts energy no allowed cycle could, so it is no fraction of the most an allowed one converts
    (null, and the reason)."""
    if viol:
        return {"fraction_of_envelope": None,
                "fraction_of_envelope_reason": f"the cycle leaves its limits ({violation_text(viol[0])})"}
    return {"fraction_of_envelope": json_value(_f(result.fraction_of_envelope, i))}


def compare_row(result: CycleResult, i: int = 0) -> dict:
    """One row of ``deg cycle compare``: a shape's harvest, densities, fraction of the envelope and verdict."""
    from ..core.verdict import verdict

    viol = verdict(result.take(np.array([i]))).violations(0)
    return {
        "shape": result.shape,
        "harvested_J": _f(result.harvested_J, i),
        "J_per_m3": json_value(_f(result.harvested_J_per_m3, i)),
        "J_per_g": json_value(_f(result.harvested_J_per_g, i)),
        **envelope_fraction_rows(result, viol, i),
        "within_limits": not viol,
        "first_violation": viol[0].limit if viol else None,
        "violation": violation_text(viol[0]) if viol else None,
        "balance_residual": _f(result.balance_residual, i),
    }


def event_label(event_column: str) -> str:
    """How a sweep names the event of a state: "d_prime_event" -> "d' by"."""
    state = event_column.removesuffix("_event").replace("_prime", "'")
    return f"{state} by"


def violation_text(v) -> str:
    """One violation as a sentence: the limit, where first, and how far past it (its worst ratio; a tension
    ratio D_T / D of 0 is a film slack whatever its charge)."""
    ratio = 1.0 + v.slack
    if v.limit == "instability" and np.isnan(v.charge_C):  # a free width at a voltage it cannot hold
        at = f"at {v.where}" if v.kind == "state" else f"along {v.where}"
        return (f"instability {at} (from stretch {v.stretch:.4g}: no state holds that voltage, the strip's "
                "width runs away below it)")
    if v.limit in ("tension", "transverse_tension") and v.charge_C and ratio <= 0.0:
        by = "; slack there even with no charge"
    elif v.limit == "instability" and ratio <= 0.0:
        by = "; unstable there even with no charge"
    else:
        by = f"; worst ratio {ratio:.4g}" if v.limit not in ("tension", "transverse_tension") or v.charge_C else ""
    if v.kind == "state":
        return f"{v.limit} at {v.where} (stretch {v.stretch:.4g}{by})"
    return f"{v.limit} along {v.where} (from stretch {v.stretch:.4g}, Q = {v.charge_C * 1e6:.4g} uC{by})"


def _margin_row(mg, binding, i=0) -> dict:
    def pick(a):
        return np.ravel(a)[i] if np.ndim(a) else a

    transverse = {} if mg.transverse_tension_margin_Pa is None else {
        "transverse_tension_margin_Pa": json_value(pick(mg.transverse_tension_margin_Pa))}
    return {
        "breakdown_ratio": json_value(pick(mg.breakdown_ratio)),
        "tension_margin_Pa": json_value(pick(mg.tension_margin_Pa)),
        **transverse,
        "emi_ratio": json_value(pick(mg.emi_ratio)),
        "rupture_ratio": json_value(pick(mg.rupture_ratio)),
        "in_fit_range": bool(pick(mg.in_fit_range)),
        "binding": str(binding),
        "slack": {k: json_value(pick(v)) for k, v in mg.slack.items()},
    }


def _control(result: CycleResult, force: bool) -> str:
    """The mechanical control as a config names it: a pressure-driven film's imposed load is its pressure."""
    if force:
        return "pressure" if result.membrane.port.pressure_driven else "force"
    return "stretch"


def limits_document(analysis, config_name: str, figures: list[str] | None = None, warnings=()) -> dict:
    """The JSON document of ``deg limits --json`` (SI units; null = infinite) of a
    :class:`~degcli.core.analysis.LimitsAnalysis`."""
    result, i = analysis.result, analysis.index
    states = {}
    for key, st in analysis.states.items():
        row = _margin_row(st.margins, st.binding)
        row["stretch"] = st.stretch
        states[key] = row
    legs = {key: {"worst": _margin_row(w.worst, w.binding), "at_stretch": w.at_stretch}
            for key, w in analysis.legs.items()}
    w, p, viol = analysis.window, analysis.pull_in, analysis.violations
    loading = result.membrane.loading
    return {
        "config": config_name,
        "shape": result.shape,
        **loading_rows(result, i),
        **geometry_rows(result, i),
        "mechanical_control": _control(result, analysis.force_control),
        "instability_counts": analysis.instability_counts,
        **{k: v for k, v in result.document_extras(i).items()
           if k in (result.event_column, "slack_without_charge", "steady_state")},
        **({"frequency_Hz": _f(result.frequency_Hz, i)} if np.isfinite(_f(result.frequency_Hz, i)) else {}),
        "states": states,
        "legs": legs,
        "window": {"phi_in_max_V": w.phi_in_max_V, "charge_max_C": w.charge_max_C, "binding": w.binding,
                   "phi_in_max_breakdown_V": w.phi_in_max_breakdown_V,
                   "phi_in_max_tension_V": w.phi_in_max_tension_V,
                   "phi_in_max_instability_V": w.phi_in_max_instability_V,
                   **({"phi_in_max_transverse_tension_V": w.phi_in_max_transverse_tension_V}
                      if loading.clamped else {}),
                   "phi_in_V": json_value(w.phi_in_V), "charge_C": json_value(w.charge_C),
                   "fraction_used": json_value(w.fraction_used),
                   **({"past_instability": list(w.past_instability)} if loading.free else {})},
        "pull_in": {"stretch": json_value(p.stretch), "voltage_V": json_value(p.voltage_V),
                    "snap_stretch": json_value(p.snap_stretch), "snap_voltage_V": json_value(p.snap_voltage_V),
                    "dead_load_Pa": p.dead_stress_Pa,
                    "dead_load_N_per_edge": analysis.dead_load_N_per_edge,
                    "start_stretch": json_value(p.start_stretch),
                    **({} if np.isnan(p.pressure_Pa) else {"pressure_Pa": p.pressure_Pa})},
        **({} if analysis.snap_through is None else {"snap_through": {
            k: json_value(v) for k, v in vars(analysis.snap_through).items()}}),
        "violations": [violation_text(v) for v in viol],
        "violation_details": violation_rows(viol),
        "within_limits": not viol,
        "envelope_J": json_value(_f(result.envelope_J, i)),
        **envelope_fraction_rows(result, viol, i),
        "warnings": list(warnings) + fit_range_warnings(result, i) + resolution_warnings(result, i),
        "figures": list(figures or []),
    }


def uq_document(result, figures: list[str] | None = None) -> dict:
    """The JSON document of ``deg uq --json`` (SI units; null = undefined)."""
    d = result.design
    doc = {
        "config": d.name, "shape": d.shape, "loading": d.loading,
        "inputs": [{"parameter": x.path, "unit": x.unit, "design_value": x.nominal, "distribution": x.distribution,
                    "description": x.description} for x in result.inputs],
        "samples": result.size, "method": result.method, "seed": result.seed,
        "invalid_samples": result.invalid_samples,
        "nominal": {"harvested_J": json_value(result.nominal["energy_J.harvested"]),
                    "within_limits": bool(result.nominal["within_limits"])},
    }
    for name, st in result.outputs.items():
        doc[name] = {k: json_value(v) for k, v in st.as_dict().items()}
    doc["probability_within_limits"] = json_value(result.probability_within_limits)
    doc["probability_within_limits_stderr"] = json_value(result.probability_stderr)
    doc["violations"] = dict(result.violations)
    doc["sensitivity"] = {out: {p: {k: json_value(v) if not isinstance(v, list) else [json_value(x) for x in v]
                                    for k, v in row.items()} for p, row in s.as_dict().items()}
                          for out, s in result.sensitivity.items()}
    if result.sensitivity:
        doc["sensitivity_base_samples"] = result.sensitivity_samples
    doc["seconds"] = result.seconds
    doc["figures"] = list(figures or [])
    return doc
