"""The constant-voltage cycle: primed at lambda_2 from phi_in, relaxed connected to that battery (phi
fixed, charge pushed back into it) to lambda_1, discharged there. Harvested: phi_in^2 (C_2 - C_1) / 2."""

from __future__ import annotations

from dataclasses import dataclass

from . import vocabulary as V
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class ConstantVoltageCycle(PrimedCycle):
    shape = "constant_voltage"
    description = "battery: primed at lambda_m, relaxed at the voltage phi_in, discharged at lambda_min"

    leg_kinds = (V.STRETCH, V.PRIME, V.RELAX_AT_VOLTAGE, V.DISCHARGE)
