"""The constant-voltage cycle: primed at lambda_2 from phi_in, relaxed connected to that battery (phi
fixed, charge pushed back into it) to lambda_1, discharged there. Harvested: phi_in^2 (C_2 - C_1) / 2."""

from __future__ import annotations

from dataclasses import dataclass

from ..legs import stretch_at_fixed_voltage
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class ConstantVoltageCycle(PrimedCycle):
    shape = "constant_voltage"
    description = "battery: primed at lambda_m, relaxed at the voltage phi_in, discharged at lambda_min"

    @classmethod
    def relaxation(cls, membrane, spec, D_c):
        return stretch_at_fixed_voltage("c->d", membrane, spec.lambda_m, spec.lambda_min, spec.phi_in_V)
