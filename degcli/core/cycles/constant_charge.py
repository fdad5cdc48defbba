"""The constant-charge cycle: primed at lambda_2 from phi_in, relaxed on open circuit (Q fixed) to
lambda_1, discharged there. Harvested: Q^2 (1/C_1 - 1/C_2) / 2."""

from __future__ import annotations

from dataclasses import dataclass

from . import vocabulary as V
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class ConstantChargeCycle(PrimedCycle):
    shape = "constant_charge"
    description = "open circuit: primed at lambda_m, relaxed with the charge held, discharged at lambda_min"

    leg_kinds = (V.STRETCH, V.PRIME, V.RELAX_OPEN, V.DISCHARGE)
