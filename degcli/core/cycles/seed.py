"""The seed's DEG cycle (Fig. 3 of the paper) as a composition of legs, for a batch of designs.

    a  (lambda_min, 0)  --stretch, no charge-->                      b  (lambda_m, 0)
    b  --charge at fixed stretch from phi_in-->                      c  (lambda_m, D_m)
    c  --open circuit relaxation until tension / breakdown / phi_out--> d'
    d' --relax and discharge along the edge of the allowable region--> a

The ideal state d is c relaxed to lambda_min at fixed charge, reported for reference.
A single design is a batch of one: ``deg cycle run`` and ``deg sweep`` share this code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..legs import DEFAULT_SCAN_POINTS, event_names
from ..membrane import Membrane
from . import vocabulary as V
from .base import CycleSpec, State, register_shape
from .quasi_static import Composed


@register_shape
@dataclass(frozen=True)
class SeedCycle(Composed):
    """The seed's cycle. Beside the common fields:

    event: event code of what ended c->d' (see legs.event_names);
    started_outside: state c already lies beyond a limit (an infeasible design).
    """

    event: np.ndarray = None
    started_outside: np.ndarray = None

    shape = "seed"
    description = "the seed's cycle: open-circuit relaxation to the first limit, then along the edge"
    states = (State("a", "a"), State("b", "b"), State("c", "c"), State("d_prime", "d'"))
    reference_states = (State("d_ideal", "d (ideal)"),)
    event_column = "d_prime_event"

    leg_kinds = (V.STRETCH, V.PRIME, V.OPEN_UNTIL_LIMIT, V.ALONG_EDGE)

    @classmethod
    def reference(cls, membrane, spec, stretch, displacement):
        """The ideal d: c relaxed to lambda_min at fixed charge."""
        return {"d_ideal": (spec.lambda_min, displacement["c"])}

    # --- energies [J] -------------------------------------------------------------
    @property
    def stretch_work_J(self):
        """Mechanical work a -> b [J]."""
        return self.legs[0].mechanical_work_J

    @property
    def charging_stored_J(self):
        """Energy stored by charging b -> c [J]: Q_m phi_in / 2 where lambda2 is prescribed (the change of F at
        fixed lambda1 where it is free: the strip widens as it charges)."""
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
    def harvested_ideal_J(self):
        """The ideal cycle a-b-c-d-a: V0 D_m^2 / (2 eps) (a_min^-2 - a_m^-2) [J] (a the areal stretch;
        equal-biaxially lambda_min^-4 - lambda_m^-4); where lambda2 is free, the open circuit's change of F
        less the uncharged film's (the harvest of the cycle relaxed at its charge to lambda_min)."""
        m, D = self.membrane, self.displacement["c"]
        lo, hi = self.spec.lambda_min, self.spec.lambda_m
        if m.loading.free:
            F = m.free_energy_density
            return m.volume_m3 * ((F(hi, 0.0) - F(lo, 0.0)) - (F(hi, D) - F(lo, D)))
        a_min, a_m = m.areal_stretch(lo), m.areal_stretch(hi)
        return m.volume_m3 * D**2 / (2.0 * m.permittivity_F_per_m) * (1.0 / (a_min * a_min) - 1.0 / (a_m * a_m))

    @property
    def harvest_to_stretch_work(self):
        """Harvested / mechanical work a -> b [-]."""
        w = self.stretch_work_J
        return self.harvested_J / np.where(w != 0, w, np.nan)

    def energy_items(self):
        return {
            "stretch_work": ("mechanical work a -> b (stretching)", self.stretch_work_J),
            "charging_stored": ("stored by charging b -> c " + ("(the change of F at fixed lambda1)"
                                                                  if self.membrane.loading.free else "(Q_m phi_in / 2)"),
                                self.charging_stored_J),
            "charging_from_source": ("drawn from the source (Q_m phi_in)", self.charging_from_source_J),
            "relax_work_c_to_d": ("mechanical work c -> d' (on the film)", self.relax_work_c_to_d_J),
            "mechanical_work_d_to_a": ("mechanical work d' -> a (on the film)", self.mechanical_work_d_to_a_J),
            "electrical_out_d_to_a": ("electrical energy out d' -> a", self.electrical_out_d_to_a_J),
            "harvested": ("harvested (area enclosed)", self.harvested_J),
            "harvested_ideal": ("ideal cycle a-b-c-d harvest", self.harvested_ideal_J),
        }

    # --- what the tables, the JSON and the sweeps add -------------------------------------
    def event_names(self):
        return event_names(self.event, ~np.isnan(self.displacement["c"]))  # (no state at c: no relaxation)

    def summary_columns(self):
        return {
            "energy_J.stretch_work": self.stretch_work_J,
            "d_prime_event": self.event_names(),
            "states.d_prime.stretch": self.stretch["d_prime"],
            "states.d_prime.voltage_V": self.voltage_V("d_prime"),
            "states.c.charge_C": self.charge_C("c"),
            # margins at c, where the charge is loaded (d' lies on the limit its event names)
            **self.margin_columns("c"),
            "infeasible": self.started_outside,
        }

    def state_notes(self, i: int = 0):
        notes = {"d_prime": ("event", str(self.event_names()[i]))}
        if bool(self.started_outside[i]):
            notes["c"] = ("beyond", str(self.event_names()[i]))
        return notes

    def document_extras(self, i: int = 0):
        return {
            "d_prime_event": str(self.event_names()[i]),
            "infeasible": bool(self.started_outside[i]),
            "harvest_to_stretch_work": float(self.harvest_to_stretch_work[i]),
        }


def run_seed_cycle(membrane: Membrane, spec: CycleSpec, scan_points: int = DEFAULT_SCAN_POINTS) -> SeedCycle:
    """Compute the seed's cycle for every design of a batch (membrane and spec broadcast to (n,))."""
    return SeedCycle.run(membrane, spec, scan_points)
