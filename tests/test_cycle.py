"""The cycle engine: the seed's numbers, energy closure, first events, and the allowable region."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from degcli.core import verdict
from degcli.core.cycles import CycleSpec, run_seed_cycle
from degcli.core.kinematics import PureShear
from degcli.core.legs import boundary_path

from conftest import MODEL_PARAMS, make_membrane


def reference_energies(m, spec, result, points=400001):
    """Brute force: the relaxation path by a dense running minimum, integrated by trapezoids."""
    lam_m, lam_a = float(spec.lambda_m), float(spec.lambda_min)
    D_m = float(result.displacement["c"][0])
    lam, D = boundary_path(m, result.spec.bounds, lam_m, D_m, lam_a, points=points)
    V0 = float(m.volume_m3[0])
    mech = V0 * np.trapezoid(m.work_stress(lam, D), lam)  # 2 s equal-biaxially, s1 in pure shear
    eps = m.permittivity_F_per_m[0]
    a_a, a_m = (float(np.ravel(m.areal_stretch(x))[0]) for x in (lam_a, lam_m))
    elec = V0 * np.trapezoid(m.nominal_field(lam, D), D) - V0 * D[-1] ** 2 / (2 * eps * a_a**2)
    # the jump at the top (an infeasible c) is a discharge at fixed stretch
    elec += V0 * (D[0] ** 2 - D_m**2) / (2 * eps * a_m**2)
    return mech, float(elec), lam, D


def test_seed_charge_and_event(seed_membrane):
    r = run_seed_cycle(seed_membrane, CycleSpec(lambda_m=4.0, phi_in_V=1000.0))
    assert r.charge_C("c")[0] * 1e6 == pytest.approx(19.8, abs=0.05)  # the seed's Q_m = 19.8 uC
    assert r.event_names()[0] == "tension"
    # MODEL.md: with the free energy's Maxwell term, tension is lost at lam ~ 2.3 (not ~2.0)
    assert r.stretch["d_prime"][0] == pytest.approx(2.3, abs=0.05)
    assert abs(r.nominal_stress_Pa("d_prime")[0]) < 1e-6
    assert abs(r.balance_residual[0]) < 1e-12
    # charging from a fixed source: half of Q phi_in is stored
    assert r.charging_stored_J[0] == pytest.approx(0.5 * r.charging_from_source_J[0], rel=1e-12)
    assert set(verdict.state_violations(r, "d_ideal")) == {"tension", "breakdown"}


def test_leg_energies_are_state_function_differences(seed_membrane):
    m = seed_membrane
    r = run_seed_cycle(m, CycleSpec(lambda_m=4.0, phi_in_V=1000.0, phi_out_V=5000.0))
    for leg in r.legs:
        dW = m.volume_m3 * (m.free_energy_density(leg.end_stretch, leg.end_displacement)
                            - m.free_energy_density(leg.start_stretch, leg.start_displacement))
        assert np.allclose(leg.mechanical_work_J + leg.electrical_work_J, dW, rtol=1e-11, atol=1e-15)


def test_ideal_harvest_is_the_capacitor_energy_difference(seed_membrane):
    r = run_seed_cycle(seed_membrane, CycleSpec(lambda_m=4.0, phi_in_V=1000.0))
    Q = r.charge_C("c")[0]
    C_m, C_a = seed_membrane.capacitance(4.0)[0], seed_membrane.capacitance(1.0)[0]
    assert r.harvested_ideal_J[0] == pytest.approx(Q**2 / 2 * (1 / C_a - 1 / C_m), rel=1e-12)


@pytest.mark.parametrize("phi_out", [np.nan, 5000.0, 3000.0, 1500.0])
@pytest.mark.parametrize("phi_in", [300.0, 1000.0, 2500.0, 6000.0])
def test_energies_match_brute_force_quadrature(seed_membrane, phi_in, phi_out):
    if phi_out <= phi_in:
        pytest.skip("phi_out must exceed phi_in")
    spec = CycleSpec(lambda_m=4.0, phi_in_V=phi_in, phi_out_V=phi_out)
    r = run_seed_cycle(seed_membrane, spec)
    mech, elec, _, _ = reference_energies(seed_membrane, spec, r)
    engine_mech = r.legs[2].mechanical_work_J[0] + r.legs[3].mechanical_work_J[0]
    engine_elec = r.legs[2].electrical_work_J[0] + r.legs[3].electrical_work_J[0]
    scale = r.stretch_work_J[0]
    assert abs(engine_mech - mech) < 2e-6 * scale
    assert abs(engine_elec - elec) < 2e-6 * scale


designs = st.fixed_dictionaries({
    "model": st.sampled_from(["ogden", "ogden2", "neo_hookean", "gent", "mooney_rivlin", "yeoh"]),
    "lambda_m": st.floats(1.3, 5.0),
    "lambda_min": st.floats(1.0, 1.2),
    "phi_in": st.floats(50.0, 20000.0),
    "phi_out_factor": st.one_of(st.none(), st.floats(1.05, 30.0)),
    "safety": st.floats(1.0, 3.0),
    "min_stress": st.one_of(st.just(0.0), st.floats(0.0, 8e3)),
    # None: equal-biaxial; else a pure-shear strip clamped at this transverse stretch
    "transverse": st.one_of(st.none(), st.floats(1.0, 3.0)),
})

PARAMS = {k: v for k, v in MODEL_PARAMS.items() if k != "arruda_boyce"}


def _run(d):
    model, params = PARAMS[d["model"]]
    m = make_membrane(model, params)
    if d["transverse"] is not None:
        m = replace(m, loading=PureShear(d["transverse"]))
    phi_out = np.nan if d["phi_out_factor"] is None else d["phi_in"] * d["phi_out_factor"]
    spec = CycleSpec(lambda_m=d["lambda_m"], phi_in_V=d["phi_in"], lambda_min=d["lambda_min"],
                     phi_out_V=phi_out, breakdown_safety=d["safety"], min_stress_Pa=d["min_stress"])
    return m, spec, run_seed_cycle(m, spec)


@settings(max_examples=150, deadline=None)
@given(d=designs)
def test_energy_closure_for_random_designs(d):
    _, _, r = _run(d)
    assert abs(r.balance_residual[0]) < 1e-9
    assert np.isfinite(r.harvested_J[0])


@settings(max_examples=40, deadline=None)
@given(d=designs)
def test_random_designs_match_brute_force_and_stay_allowed(d):
    m, spec, r = _run(d)
    mech, elec, lam, D = reference_energies(m, spec, r, points=200001)
    engine_mech = r.legs[2].mechanical_work_J[0] + r.legs[3].mechanical_work_J[0]
    engine_elec = r.legs[2].electrical_work_J[0] + r.legs[3].electrical_work_J[0]
    scale = r.stretch_work_J[0] + abs(r.charging_stored_J[0]) + abs(engine_elec)
    assert abs(engine_mech - mech) < 1e-5 * scale
    assert abs(engine_elec - elec) < 1e-5 * scale
    # below d' the path never leaves the allowable region
    below = lam <= r.stretch["d_prime"][0]
    lam, D = lam[below], D[below]
    tol = 1e-9
    s = m.nominal_stress(lam, D)
    s_mech = m.material.stress(lam)
    charged = D > 0
    assert np.all(s[charged] >= spec.min_stress_Pa - tol * (np.abs(s_mech[charged]) + 1.0))
    if m.loading.clamped:
        s2 = m.transverse_stress(lam, D)
        s2_mech = m.loading.transverse_stress(m.material, lam)
        assert np.all(s2[charged] >= spec.min_stress_Pa - tol * (np.abs(s2_mech[charged]) + 1.0))
    assert np.all(m.true_field(lam, D) <= m.breakdown_field(lam) / spec.breakdown_safety * (1 + tol))
    if not np.isnan(spec.phi_out_V):
        assert np.all(m.voltage(lam, D) <= spec.phi_out_V * (1 + tol))


def test_first_crossing_of_a_non_monotonic_breakdown_curve():
    # E_B = 60 (lam - 3.1)^2 + 20 MV/m dips below the open-circuit field near lam = 3.1 and rises again:
    # positive margin at both ends, so one bracket over [1, 4] would see no event at all.
    coeffs = [60.0, -372.0, 60.0 * 3.1**2 + 20.0]
    m = make_membrane(breakdown_MV=coeffs)
    spec = CycleSpec(lambda_m=4.0, phi_in_V=1000.0)
    r = run_seed_cycle(m, spec)
    assert r.event_names()[0] == "breakdown"
    lam = np.linspace(4.0, 1.0, 3_000_001)
    D_m = r.displacement["c"][0]
    margin = m.breakdown.field(lam) - m.true_field(lam, D_m)
    assert margin[0] > 0 and margin[-1] > 0
    first = lam[np.argmax(margin < 0)]
    assert r.stretch["d_prime"][0] == pytest.approx(first, abs=2e-6)
    assert abs(m.true_field(r.stretch["d_prime"][0], D_m)[0] / m.breakdown.field(r.stretch["d_prime"][0])[0] - 1) < 1e-10
    # the boundary leg follows the dip, holds its charge while the curve rises, then meets tension
    mech, elec, _, _ = reference_energies(m, spec, r)
    assert r.legs[2].mechanical_work_J[0] + r.legs[3].mechanical_work_J[0] == pytest.approx(mech, rel=1e-5)
    assert r.legs[3].electrical_work_J[0] == pytest.approx(elec, rel=1e-5)
    assert abs(r.balance_residual[0]) < 1e-12


def test_output_voltage_event_and_constant_voltage_discharge(seed_membrane):
    r = run_seed_cycle(seed_membrane, CycleSpec(lambda_m=4.0, phi_in_V=1000.0, phi_out_V=3000.0))
    assert r.event_names()[0] == "output_voltage"
    assert r.voltage_V("d_prime")[0] == pytest.approx(3000.0, rel=1e-11)


def test_infeasible_design_is_reported_not_an_error(seed_membrane):
    # 20 kV at lambda_m = 4 gives a true field of 320 MV/m, far beyond E_B(4) = 85 MV/m
    r = run_seed_cycle(seed_membrane, CycleSpec(lambda_m=4.0, phi_in_V=20000.0))
    assert bool(r.started_outside[0])
    assert r.event_names()[0] in ("breakdown", "tension")
    assert r.stretch["d_prime"][0] == 4.0
    assert abs(r.balance_residual[0]) < 1e-12


def test_relaxed_event_when_no_limit_is_met():
    # a stiff film with a tiny charge keeps tension all the way down
    m = make_membrane("neo_hookean", {"mu": 1e6})
    r = run_seed_cycle(m, CycleSpec(lambda_m=2.0, phi_in_V=10.0, lambda_min=1.2))
    assert r.event_names()[0] == "relaxed"
    assert r.stretch["d_prime"][0] == 1.2
    # the relaxed cycle harvests exactly the ideal cycle
    assert r.harvested_J[0] == pytest.approx(r.harvested_ideal_J[0], rel=1e-12)


def test_batch_equals_single_designs():
    n = 7
    m = make_membrane(n=n)
    lam_m = np.linspace(2.0, 4.5, n)
    phi = np.linspace(500.0, 4000.0, n)
    batch = run_seed_cycle(m, CycleSpec(lambda_m=lam_m, phi_in_V=phi))
    for i in range(n):
        one = run_seed_cycle(make_membrane(), CycleSpec(lambda_m=lam_m[i], phi_in_V=phi[i]))
        assert one.harvested_J[0] == batch.harvested_J[i]
        assert one.stretch["d_prime"][0] == batch.stretch["d_prime"][i]
        assert one.event_names()[0] == batch.event_names()[i]
