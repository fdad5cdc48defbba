"""The constant-field cycle: primed at lambda_2 from phi_in, relaxed holding the true field of c, E =
phi_in lambda_2^2 / L3 (D = eps lam^2 E), to lambda_1, discharged there.
Harvested: 2 eps E^2 V0 ln(lambda_2 / lambda_1)."""

from __future__ import annotations

from dataclasses import dataclass

from ..legs import stretch_at_fixed_true_field
from .base import register_shape
from .primed import PrimedCycle


@register_shape
@dataclass(frozen=True)
class ConstantFieldCycle(PrimedCycle):
    shape = "constant_field"
    description = "constant true field: primed at lambda_m, relaxed at the field of c, discharged at lambda_min"

    @classmethod
    def relaxation(cls, membrane, spec, D_c):
        field = membrane.true_field(spec.lambda_m, D_c)
        return stretch_at_fixed_true_field("c->d", membrane, spec.lambda_m, spec.lambda_min, field)
