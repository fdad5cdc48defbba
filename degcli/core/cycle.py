"""The seed's DEG cycle (Fig. 3 of the paper) as a composition of legs, for a batch of designs.

    a  (lambda_min, 0)  --stretch, no charge-->                      b  (lambda_m, 0)
    b  --charge at fixed stretch from phi_in-->                      c  (lambda_m, D_m)
    c  --open circuit relaxation until tension / breakdown / phi_out--> d'
    d' --relax and discharge along the edge of the allowable region--> a

The ideal state d is c relaxed to lambda_min at fixed charge, reported for reference.
A single design is a batch of one: ``deg cycle run`` and ``deg sweep`` share this code.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .legs import (
    DEFAULT_SCAN_POINTS,
    BoundaryLimits,
    Leg,
    charge_at_fixed_stretch,
    event_names,
    relax_along_boundary,
    boundary_path,
    stretch_at_fixed_charge,
)
from .membrane import Membrane

STATE_NAMES = ("a", "b", "c", "d_prime", "d_ideal")


@dataclass(frozen=True)
class CycleSpec:
    """The operating cycle, per design (arrays of shape (n,), or scalars).

    lambda_m: stretch at b and c [-]; lambda_min: relaxed stretch at a [-];
    phi_in_V: priming voltage [V]; phi_out_V: output voltage [V] (nan: none);
    breakdown_safety: E <= E_B / safety [-]; min_stress_Pa: loss of tension below it [Pa].
    """

    lambda_m: np.ndarray
    phi_in_V: np.ndarray
    lambda_min: np.ndarray = 1.0
    phi_out_V: np.ndarray = np.nan
    breakdown_safety: np.ndarray = 1.0
    min_stress_Pa: np.ndarray = 0.0

    def broadcast(self, n: int) -> "CycleSpec":
        return CycleSpec(**{f.name: np.broadcast_to(np.asarray(getattr(self, f.name), float), (n,)).copy()
                            for f in fields(self)})

    def take(self, idx) -> "CycleSpec":
        return CycleSpec(**{f.name: np.asarray(getattr(self, f.name))[idx] for f in fields(self)})

    @property
    def bounds(self) -> BoundaryLimits:
        return BoundaryLimits(self.min_stress_Pa, self.breakdown_safety, self.phi_out_V)


@dataclass(frozen=True)
class CycleResult:
    """A batch of computed cycles. Arrays of shape (n,); energies are work done ON the film [J]
    unless named otherwise.

    stretch, displacement: dict state name -> array ([-], [C/m^2]).
    legs: the four legs a->b, b->c, c->d', d'->a.
    event: event code of what ended c->d' (see legs.event_names).
    started_outside: state c already lies beyond a limit (an infeasible design).
    """

    membrane: Membrane
    spec: CycleSpec
    stretch: dict
    displacement: dict
    legs: tuple[Leg, Leg, Leg, Leg]
    event: np.ndarray
    started_outside: np.ndarray

    @property
    def size(self) -> int:
        return int(np.size(self.event))

    # --- energies [J] -------------------------------------------------------------
    @property
    def stretch_work_J(self):
        """Mechanical work a -> b [J]."""
        return self.legs[0].mechanical_work_J

    @property
    def charging_stored_J(self):
        """Energy stored by charging b -> c, Q_m phi_in / 2 [J]."""
        return self.legs[1].electrical_work_J

    @property
    def charging_from_source_J(self):
        """Energy drawn from the priming source, Q_m phi_in [J]."""
        return self.charge_C("c") * self.spec.phi_in_V

    @property
    def relax_work_c_to_d_J(self):
        """Mechanical work done on the film c -> d' [J] (negative: the film does work)."""
        return self.legs[2].mechanical_work_J

    @property
    def mechanical_work_d_to_a_J(self):
        """Mechanical work done on the film d' -> a [J]."""
        return self.legs[3].mechanical_work_J

    @property
    def electrical_out_d_to_a_J(self):
        """Electrical energy delivered by the film d' -> a [J]."""
        return -self.legs[3].electrical_work_J

    @property
    def mechanical_net_J(self):
        return sum(leg.mechanical_work_J for leg in self.legs)

    @property
    def electrical_net_J(self):
        return sum(leg.electrical_work_J for leg in self.legs)

    @property
    def harvested_J(self):
        """Harvested energy per cycle, -(sum of electrical work on the film) [J]: the enclosed area."""
        return -self.electrical_net_J

    @property
    def harvested_ideal_J(self):
        """The ideal cycle a-b-c-d-a: V0 D_m^2 / (2 eps) (lambda_min^-4 - lambda_m^-4) [J]."""
        m, D = self.membrane, self.displacement["c"]
        return m.volume_m3 * D**2 / (2.0 * m.permittivity_F_per_m) * (
            self.spec.lambda_min**-4.0 - self.spec.lambda_m**-4.0)

    @property
    def balance_residual(self):
        """(mechanical net + electrical net) / (sum of |leg energies|) [-]: zero for a closed cycle."""
        scale = sum(np.abs(leg.mechanical_work_J) + np.abs(leg.electrical_work_J) for leg in self.legs)
        return (self.mechanical_net_J + self.electrical_net_J) / np.where(scale > 0, scale, 1.0)

    @property
    def harvested_J_per_m3(self):
        return self.harvested_J / self.membrane.volume_m3

    @property
    def harvested_J_per_g(self):
        """Per mass [J/g]; nan when no density is given."""
        return self.harvested_J / (self.membrane.mass_kg * 1e3)

    @property
    def harvest_to_stretch_work(self):
        """Harvested / mechanical work a -> b [-]."""
        w = self.stretch_work_J
        return self.harvested_J / np.where(w != 0, w, np.nan)

    # --- states -------------------------------------------------------------------
    def event_names(self):
        return event_names(self.event)

    def charge_C(self, state):
        return self.membrane.charge(self.displacement[state])

    def voltage_V(self, state):
        return self.membrane.voltage(self.stretch[state], self.displacement[state])

    def nominal_stress_Pa(self, state):
        return self.membrane.nominal_stress(self.stretch[state], self.displacement[state])

    def true_field_V_per_m(self, state):
        return self.membrane.true_field(self.stretch[state], self.displacement[state])

    def breakdown_field_V_per_m(self, state):
        return self.membrane.breakdown.field(self.stretch[state])


def run_seed_cycle(membrane: Membrane, spec: CycleSpec, scan_points: int = DEFAULT_SCAN_POINTS) -> CycleResult:
    """Compute the seed's cycle for every design of a batch (membrane and spec broadcast to (n,))."""
    n = max(np.size(getattr(spec, f.name)) for f in fields(spec))
    n = max(n, np.size(membrane.permittivity_F_per_m), np.size(membrane.L3_m))
    spec = spec.broadcast(n)
    lam_a, lam_m = spec.lambda_min, spec.lambda_m
    zero = np.zeros(n)
    D_m = membrane.displacement_at_voltage(lam_m, spec.phi_in_V) * np.ones(n)

    ab = stretch_at_fixed_charge("a->b", membrane, lam_a, lam_m, zero)
    bc = charge_at_fixed_stretch("b->c", membrane, lam_m, zero, D_m)
    relax = relax_along_boundary(membrane, spec.bounds, lam_m, D_m, lam_a, scan_points=scan_points)
    stretch = {"a": lam_a, "b": lam_m, "c": lam_m, "d_prime": relax.d_prime_stretch, "d_ideal": lam_a}
    displacement = {"a": zero, "b": zero, "c": D_m, "d_prime": relax.d_prime_displacement, "d_ideal": D_m}
    return CycleResult(membrane, spec, stretch, displacement, (ab, bc, relax.open_circuit, relax.boundary),
                       relax.event, relax.started_outside)


def sample_legs(result: CycleResult, i: int = 0, points: int = 400) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The legs of design i sampled as (stretch, displacement) arrays, keyed by leg name."""
    one = np.array([i])
    m, spec = result.membrane.take(one), result.spec.take(one)
    lam_a, lam_m = float(spec.lambda_min[0]), float(spec.lambda_m[0])
    D_m = float(result.displacement["c"][i])
    lam_d = float(result.stretch["d_prime"][i])
    ab = np.linspace(lam_a, lam_m, points), np.zeros(points)
    bc = np.full(points, lam_m), np.linspace(0.0, D_m, points)
    cd = np.linspace(lam_m, lam_d, points), np.full(points, D_m)
    lam, D = boundary_path(m, spec.bounds, lam_d, D_m, lam_a, points=4 * points)
    # the last charge is discharged at lambda_min
    lam = np.concatenate([lam, [lam_a]])
    D = np.concatenate([D, [0.0]])
    return {"a->b": ab, "b->c": bc, "c->d'": cd, "d'->a": (lam, D)}
