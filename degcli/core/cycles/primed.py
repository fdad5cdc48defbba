"""The textbook cycles' common frame: four states and four legs between lambda_1 and lambda_2.

    a  (lambda_1, 0)  --stretch, no charge-->            b  (lambda_2, 0)
    b  --prime at fixed stretch-->                        c  (lambda_2, D_c)
    c  --relax, the way the shape prescribes-->           d  (lambda_1, D_d)
    d  --discharge at fixed stretch-->                    a

with lambda_1 = ``lambda_min`` and lambda_2 = ``lambda_m``. A shape module subclasses
:class:`PrimedCycle` and declares its relaxation leg (a kind of ``cycles.vocabulary``) and what it primes
to; everything else (states, the other legs, energies, columns) is here, and both engines run it.
"""

from __future__ import annotations

from typing import ClassVar

from . import vocabulary as V
from .base import State
from .quasi_static import Composed


class PrimedCycle(Composed):
    """A cycle stretched uncharged, primed at lambda_2, relaxed to lambda_1 and discharged there."""

    states = (State("a", "a"), State("b", "b"), State("c", "c"), State("d", "d"))
    #: the cycle inputs this shape does not read (a config that sets one is warned)
    unused_inputs: ClassVar[frozenset[str]] = frozenset({"phi_out"})

    leg_kinds = (V.STRETCH, V.PRIME, V.RELAX_OPEN, V.DISCHARGE)

    def energy_items(self):
        out = super().energy_items()
        harvested = out.pop("harvested")
        out["charging_from_source"] = ("drawn from the priming source (Q_c phi_c)",
                                       self.charge_C("c") * self.voltage_V("c"))
        out["harvested"] = harvested
        return out

    def summary_columns(self):
        return {"states.c.charge_C": self.charge_C("c"), "states.d.voltage_V": self.voltage_V("d"),
                **self.margin_columns("c")}
