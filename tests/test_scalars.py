"""The core takes scalars, lists or arrays wherever its docstrings say so."""

import numpy as np
import pytest

from degcli.core import legs, limits, margins, planes
from degcli.core.breakdown import BreakdownFit
from degcli.core.cycles import CycleSpec, run_seed_cycle
from degcli.core.materials import Hyperelastic, invariants
from degcli.core.membrane import Membrane
from degcli.core.verdict import verdict

SCALAR_MEMBRANE = Membrane(Hyperelastic("neo_hookean", {"mu": 2e4}), 4.8e-11,
                           BreakdownFit(np.array([2.5e6, 10e6, 16e6])), 0.04, 0.04, 1e-3)
OGDEN = Hyperelastic("ogden", {"mu": [29.54e3], "alpha": [1.615]})

FUNCTIONS = {
    "invariants": lambda lam: invariants(lam)[0],
    "strain_energy": lambda lam: OGDEN.strain_energy(lam),
    "stress": lambda lam: OGDEN.stress(lam, "uniaxial"),
    "stress_derivative": lambda lam: OGDEN.stress_derivative(lam),
    "breakdown_field": lambda lam: SCALAR_MEMBRANE.breakdown.field(lam),
    "free_energy_density": lambda lam: SCALAR_MEMBRANE.free_energy_density(lam, 1e-4),
    "nominal_stress": lambda lam: SCALAR_MEMBRANE.nominal_stress(lam, 1e-4),
    "true_field": lambda lam: SCALAR_MEMBRANE.true_field(lam, 1e-4),
    "capacitance": lambda lam: SCALAR_MEMBRANE.capacitance(lam),
    "voltage": lambda lam: SCALAR_MEMBRANE.voltage(lam, 1e-4),
    "tension_boundary_sq": lambda lam: limits.tension_boundary_sq(SCALAR_MEMBRANE, lam),
    "breakdown_boundary_sq": lambda lam: limits.breakdown_boundary_sq(SCALAR_MEMBRANE, lam),
    "emi_boundary_sq": lambda lam: limits.emi_boundary_sq(SCALAR_MEMBRANE, lam),
    "breakdown_stress": lambda lam: limits.breakdown_stress(SCALAR_MEMBRANE, lam),
    "breakdown_ratio": lambda lam: limits.breakdown_ratio(SCALAR_MEMBRANE, lam, 1e-4),
    "tension_margin": lambda lam: limits.tension_margin(SCALAR_MEMBRANE, lam, 1e-4),
    "free_membrane_voltage": lambda lam: margins.free_membrane_voltage(SCALAR_MEMBRANE, lam),
    "state_margins": lambda lam: margins.state_margins(SCALAR_MEMBRANE, lam, 1e-4).breakdown_ratio,
    "slacks": lambda lam: margins.slacks(SCALAR_MEMBRANE, lam, 1e-4)["tension"],
    "planes.curve": lambda lam: planes.curve(SCALAR_MEMBRANE, lam, 1e-4).voltage_V,
    "leg fixed charge": lambda lam: legs.stretch_at_fixed_charge("x", SCALAR_MEMBRANE, 1.0, lam, 1e-5).mechanical_work_J,
    "leg fixed voltage": lambda lam: legs.stretch_at_fixed_voltage("x", SCALAR_MEMBRANE, 1.0, lam, 500.0).electrical_work_J,
    "leg fixed field": lambda lam: legs.stretch_at_fixed_true_field("x", SCALAR_MEMBRANE, 1.0, lam, 1e6).electrical_work_J,
    "leg fixed stretch": lambda lam: legs.charge_at_fixed_stretch("x", SCALAR_MEMBRANE, lam, 0.0, 1e-5).electrical_work_J,
}


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_scalar_list_and_array_agree(name):
    f = FUNCTIONS[name]
    values = [1.5, 2.0, 3.5]
    from_array = np.asarray(f(np.array(values)), float)
    from_list = np.asarray(f(values), float)
    assert from_array.shape[-1] == 3 and np.array_equal(from_list, from_array)
    for k, v in enumerate(values):
        assert np.ravel(f(v))[0] == pytest.approx(np.ravel(from_array)[k], rel=1e-14)


def test_a_membrane_of_scalars_runs_a_cycle_and_its_verdict():
    r = run_seed_cycle(SCALAR_MEMBRANE, CycleSpec(lambda_m=3.0, phi_in_V=1000.0))
    assert r.size == 1 and abs(r.balance_residual[0]) < 1e-12
    assert verdict(r).within_limits.shape == (1,)
    lists = run_seed_cycle(SCALAR_MEMBRANE, CycleSpec(lambda_m=[2.5, 3.0], phi_in_V=[800.0, 1000.0]))
    assert lists.harvested_J[1] == pytest.approx(r.harvested_J[0], rel=1e-12)
    assert SCALAR_MEMBRANE.take(np.array([0])).material.stress(2.0) == pytest.approx(2e4 * (2 - 2**-5))
