"""The constant-charge cycle: primed at lambda_2 from phi_in, relaxed on open circuit (Q fixed) to
lambda_1, discharged there. Harvested: Q^2 (1/C_1 - 1/C_2) / 2."""

from __future__ import annotations

from dataclasses import dataclass

from ..legs import stretch_at_fixed_charge
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class ConstantChargeCycle(PrimedCycle):
    shape = "constant_charge"
    description = "open circuit: primed at lambda_m, relaxed with the charge held, discharged at lambda_min"

    @classmethod
    def relaxation(cls, membrane, spec, D_c):
        return stretch_at_fixed_charge("c->d", membrane, spec.lambda_m, spec.lambda_min, D_c)
