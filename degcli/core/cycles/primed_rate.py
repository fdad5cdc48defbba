"""The textbook shapes and the envelope run in time (the frame of ``primed.py``):

    a  --stretch lambda_min -> lambda_m over the first stretch_fraction of the period, no charge--> b
    b  --prime, instantaneous--> c
    c  --relax over the rest of the period, the circuit as the shape prescribes--> d
    d  --discharge at lambda_min, instantaneous--> a

The circuit on c -> d: open (constant charge; leakage alone moves it), the battery phi_in (constant
voltage), the true field of c (constant field), or the edge of the allowable region with the branches'
stress in the tension limit and, under force control, the equilibrium spring's instability limit (the
envelope, charged at c to that edge, as the elastic envelope is). Each shape is a row of
``LAWS``; the rest is :class:`~degcli.core.cycles.in_time.InTime`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import limits
from ..legs import NO_CHARGE, charge_at_fixed_stretch
from ..rate import curves_sq, run_along_edge, run_driven, run_held, run_stretch, series_leg
from .base import register_rate_shape
from .constant_charge import ConstantChargeCycle
from .constant_field import ConstantFieldCycle
from .constant_voltage import ConstantVoltageCycle
from .envelope import EnvelopeCycle
from .in_time import InTime, constant_leg, stored_change_J


class RatePrimedCycle(InTime):
    """A primed shape in time; ``law`` names its circuit on c -> d: held, voltage, field or edge."""

    law = "held"

    @classmethod
    def _one_cycle(cls, membrane, spec, branches, leakage, ramps, e0, steps):
        n = spec.lambda_m.size
        up, down = ramps
        V0 = membrane.volume_m3 * np.ones(n)
        eps = membrane.permittivity_F_per_m * np.ones(n)
        lam_1, lam_2 = spec.lambda_min, spec.lambda_m
        zero = np.zeros(n)
        s_ab, w_ab = run_stretch(membrane, branches, up, e0, steps)
        s_b = s_ab.branch_stress[-1]
        force = np.broadcast_to(np.asarray(spec.force_control, bool), (n,))
        if cls.law == "edge":  # charged at c to the lowest limit, the branches' stress in the tension one
            D_c = np.sqrt(np.maximum(np.min(curves_sq(membrane, spec.bounds, lam_2, s_b, force), axis=0), 0.0))
        else:
            D_c = membrane.displacement_at_voltage(lam_2, spec.phi_in_V) * np.ones(n)
        t_c, t_d = down.start_s, down.start_s + down.duration_s
        if cls.law == "held":
            s_cd, w_cd = run_held(membrane, branches, leakage, down, s_ab.e_end, D_c, t_c, t_d, steps)
            guarantees = frozenset()
        elif cls.law == "edge":
            s_cd, w_cd = run_along_edge(membrane, branches, leakage, spec.bounds, down, s_ab.e_end, D_c, t_c, t_d,
                                        steps, force)
            # run_along_edge discharges what is left; here d -> a does
            w_cd = replace(w_cd, electrical=w_cd.electrical + s_cd.D[-1] ** 2 / (2.0 * eps * s_cd.lam[-1] ** 4))
            guarantees = frozenset({limits.BREAKDOWN})
        else:
            if cls.law == "voltage":
                k = eps * spec.phi_in_V / membrane.L3_m

                def law(lam):
                    return k * lam**4
            else:
                E_c = membrane.true_field(lam_2, D_c)

                def law(lam):
                    return eps * lam**2 * E_c
            s_cd, w_cd = run_driven(membrane, branches, leakage, down, s_ab.e_end, t_c, t_d, steps, law)
            guarantees = frozenset()
        D_d = s_cd.D[-1]
        s_d = s_cd.branch_stress[-1]
        legs = (series_leg("a->b", membrane, s_ab, w_ab, NO_CHARGE),
                constant_leg(charge_at_fixed_stretch("b->c", membrane, lam_2, zero, D_c), s_b),
                series_leg("c->d", membrane, s_cd, w_cd, guarantees),
                constant_leg(charge_at_fixed_stretch("d->a", membrane, lam_1, D_d, zero), s_d))
        stretch = {"a": lam_1, "b": lam_2, "c": lam_2, "d": lam_1}
        displacement = {"a": zero, "b": zero, "c": D_c, "d": D_d}
        offsets = {"a": s_ab.branch_stress[0], "b": s_b, "c": s_b, "d": s_d}
        stored = stored_change_J(membrane, branches, lam_1, e0, s_cd.e_end)
        return cls(membrane, spec, stretch, displacement, legs, viscous_J=V0 * (w_ab.viscous + w_cd.viscous),
                   leakage_J=V0 * w_cd.leakage, stored_change_J=stored, state_stress_offset_Pa=offsets,
                   series=(s_ab, s_cd), start_log_xi=np.array(e0, float))


@register_rate_shape
@dataclass(frozen=True)
class RateConstantChargeCycle(RatePrimedCycle, ConstantChargeCycle):
    law = "held"
    description = "open circuit, run in time: the charge of c held (leakage alone drains it), discharged at lambda_min"


@register_rate_shape
@dataclass(frozen=True)
class RateConstantVoltageCycle(RatePrimedCycle, ConstantVoltageCycle):
    law = "voltage"
    description = "battery, run in time: relaxed at the voltage phi_in (the battery makes up the leakage)"


@register_rate_shape
@dataclass(frozen=True)
class RateConstantFieldCycle(RatePrimedCycle, ConstantFieldCycle):
    law = "field"
    description = "constant true field, run in time: relaxed at the field of c"


@register_rate_shape
@dataclass(frozen=True)
class RateEnvelopeCycle(RatePrimedCycle, EnvelopeCycle):
    law = "edge"
    description = ("the edge of the allowable region, run in time: charged to it at lambda_m and relaxed along it, "
                   "the branches' stress in the tension limit")
