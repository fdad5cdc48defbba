"""The textbook cycles' common frame: four states and four legs between lambda_1 and lambda_2.

    a  (lambda_1, 0)  --stretch, no charge-->            b  (lambda_2, 0)
    b  --prime at fixed stretch-->                        c  (lambda_2, D_c)
    c  --relax, the way the shape prescribes-->           d  (lambda_1, D_d)
    d  --discharge at fixed stretch-->                    a

with lambda_1 = ``lambda_min`` and lambda_2 = ``lambda_m``. A shape module subclasses
:class:`PrimedCycle` and gives the charge at c and the relaxation leg; everything else (states, the
other legs, energies, columns) is here.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .. import limits
from ..legs import Leg, charge_at_fixed_stretch, stretch_at_fixed_charge
from ..membrane import Membrane
from .base import CycleResult, CycleSpec, State, batch_size


class PrimedCycle(CycleResult):
    """A cycle stretched uncharged, primed at lambda_2, relaxed to lambda_1 and discharged there."""

    states = (State("a", "a"), State("b", "b"), State("c", "c"), State("d", "d"))
    #: the cycle inputs this shape does not read (a config that sets one is warned)
    unused_inputs: ClassVar[frozenset[str]] = frozenset({"phi_out"})

    @classmethod
    def primed_displacement(cls, membrane: Membrane, spec: CycleSpec) -> np.ndarray:
        """D at c [C/m^2]: by default the charge phi_in puts on the film at lambda_2."""
        return membrane.displacement_at_voltage(spec.lambda_m, spec.phi_in_V)

    @classmethod
    def relaxation(cls, membrane: Membrane, spec: CycleSpec, D_c: np.ndarray) -> Leg:
        """The leg c -> d from (lambda_2, D_c) to lambda_1."""
        raise NotImplementedError

    @classmethod
    def run(cls, membrane: Membrane, spec: CycleSpec) -> "PrimedCycle":
        n = batch_size(membrane, spec)
        spec = spec.broadcast(n)
        lam_1, lam_2 = spec.lambda_min, spec.lambda_m
        zero = np.zeros(n)
        D_c = cls.primed_displacement(membrane, spec) * np.ones(n)
        ab = stretch_at_fixed_charge("a->b", membrane, lam_1, lam_2, zero)
        bc = charge_at_fixed_stretch("b->c", membrane, lam_2, zero, D_c)
        cd = cls.relaxation(membrane, spec, D_c)
        D_d = cd.end_displacement * np.ones(n)
        da = charge_at_fixed_stretch("d->a", membrane, lam_1, D_d, zero)
        stretch = {"a": lam_1, "b": lam_2, "c": lam_2, "d": lam_1}
        displacement = {"a": zero, "b": zero, "c": D_c, "d": D_d}
        return cls(membrane, spec, stretch, displacement, (ab, bc, cd, da))

    def energy_items(self):
        out = super().energy_items()
        harvested = out.pop("harvested")
        out["charging_from_source"] = ("drawn from the priming source (Q_c phi_c)",
                                       self.charge_C("c") * self.voltage_V("c"))
        out["harvested"] = harvested
        return out

    def summary_columns(self):
        m, s = self.membrane, self.spec
        lam_c, D_c = self.stretch["c"], self.displacement["c"]
        return {
            "states.c.charge_C": self.charge_C("c"),
            "states.d.voltage_V": self.voltage_V("d"),
            "states.c.breakdown_margin": limits.breakdown_ratio(m, lam_c, D_c, s.breakdown_safety),
            "states.c.tension_margin_Pa": limits.tension_margin(m, lam_c, D_c, s.min_stress_Pa),
        }
