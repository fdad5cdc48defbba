"""The constant-field cycle: primed at lambda_2 from phi_in, relaxed holding the true field of c, E =
phi_in lambda_2^2 / L3 (D = eps lam^2 E), to lambda_1, discharged there.
Harvested: 2 eps E^2 V0 ln(lambda_2 / lambda_1)."""

from __future__ import annotations

from dataclasses import dataclass

from . import vocabulary as V
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class ConstantFieldCycle(PrimedCycle):
    shape = "constant_field"
    description = "constant true field: primed at lambda_m, relaxed at the field of c, discharged at lambda_min"

    leg_kinds = (V.STRETCH, V.PRIME, V.RELAX_AT_FIELD, V.DISCHARGE)
