"""The envelope cycle, the most a cycle within the limits converts (Koh et al. 2011): stretched
uncharged, charged at lambda_2 to the upper edge of the allowable region, relaxed along that edge (the
lowest of the tension, breakdown / S and output-voltage limits, and instability under force control),
discharged at lambda_1. Harvested: V0 * integral 2 D_up^2 / (eps lam^5) dlam. It needs no phi_in."""

from __future__ import annotations

from dataclasses import dataclass

from . import vocabulary as V
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class EnvelopeCycle(PrimedCycle):
    shape = "envelope"
    description = "maximum energy: charged to the edge of the allowable region at lambda_m, relaxed along it"
    unused_inputs = frozenset({"phi_in"})

    prime_to = V.PRIME_TO_EDGE
    leg_kinds = (V.STRETCH, V.PRIME, V.RELAX_ON_EDGE, V.DISCHARGE)
