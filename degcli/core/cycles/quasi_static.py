"""The quasi-static runner: every kind of the leg vocabulary (``cycles.vocabulary``) for an elastic film,
in the exact closed forms of ``core.legs`` and ``core.envelope``, and the walk that composes a shape's
declared legs into its cycle.

A shape is a :class:`Composed` subclass that declares ``leg_kinds`` (and ``prime_to``); its form in time
(``cycles.in_time``) walks the same declaration with the engine in time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import limits
from ..envelope import edge_leg, upper_edge_sq
from ..legs import (
    DEFAULT_SCAN_POINTS,
    charge_at_fixed_stretch,
    relax_along_boundary,
    stretch_at_fixed_charge,
    stretch_at_fixed_true_field,
    stretch_at_fixed_voltage,
)
from ..membrane import Membrane
from . import vocabulary as V
from .base import CycleResult, CycleSpec, batch_size


@dataclass
class Walk:
    """The state a walk along a shape's legs carries from leg to leg (arrays (n,))."""

    membrane: Membrane
    spec: CycleSpec
    stretch: np.ndarray
    displacement: np.ndarray
    prime_to: str
    scan_points: int = DEFAULT_SCAN_POINTS
    #: what a leg leaves for the next (the seed's relaxation computes its two legs together)
    relaxation: object = None
    #: result fields besides the common ones (the seed's event)
    extra: dict = None


def primed_displacement(membrane: Membrane, spec: CycleSpec, prime_to: str, lam):
    """D the PRIME leg charges the film to at stretch lam [C/m^2]: from phi_in, or to the upper edge."""
    if prime_to == V.PRIME_TO_EDGE:
        return np.sqrt(upper_edge_sq(membrane, spec, lam))
    return membrane.displacement_at_voltage(lam, spec.phi_in_V)


def _stretch(w: Walk, name, next_name):
    leg = stretch_at_fixed_charge(name, w.membrane, w.stretch, w.spec.lambda_m, w.displacement)
    w.stretch = w.spec.lambda_m
    return leg


def _prime(w: Walk, name, next_name):
    D_c = primed_displacement(w.membrane, w.spec, w.prime_to, w.stretch) * np.ones(np.size(w.stretch))
    leg = charge_at_fixed_stretch(name, w.membrane, w.stretch, w.displacement, D_c)
    w.displacement = D_c
    return leg


def _open_until_limit(w: Walk, name, next_name):
    relax = relax_along_boundary(w.membrane, w.spec.bounds, w.stretch, w.displacement, w.spec.lambda_min,
                                 scan_points=w.scan_points, open_name=name, boundary_name=next_name)
    w.relaxation = relax
    w.extra.update(event=relax.event, started_outside=relax.started_outside)
    w.stretch, w.displacement = relax.d_prime_stretch, relax.d_prime_displacement
    return relax.open_circuit


def _along_edge(w: Walk, name, next_name):
    if w.relaxation is None:  # on its own: from where the film is, holding nothing back
        w.relaxation = relax_along_boundary(w.membrane, w.spec.bounds, w.stretch, w.displacement,
                                            w.spec.lambda_min, scan_points=w.scan_points, boundary_name=name)
    leg = w.relaxation.boundary
    w.stretch, w.displacement = w.spec.lambda_min, np.zeros(np.size(w.stretch))
    return leg


def _relax_open(w: Walk, name, next_name):
    return _relaxed(w, stretch_at_fixed_charge(name, w.membrane, w.stretch, w.spec.lambda_min, w.displacement))


def _relax_at_voltage(w: Walk, name, next_name):
    return _relaxed(w, stretch_at_fixed_voltage(name, w.membrane, w.stretch, w.spec.lambda_min, w.spec.phi_in_V))


def _relax_at_field(w: Walk, name, next_name):
    field = w.membrane.true_field(w.stretch, w.displacement)
    return _relaxed(w, stretch_at_fixed_true_field(name, w.membrane, w.stretch, w.spec.lambda_min, field))


def _relax_on_edge(w: Walk, name, next_name):
    return _relaxed(w, edge_leg(name, w.membrane, w.spec, w.stretch, w.spec.lambda_min))


def _relaxed(w: Walk, leg):
    n = np.size(w.stretch)
    w.stretch, w.displacement = leg.end_stretch * np.ones(n), leg.end_displacement * np.ones(n)
    return leg


def _discharge(w: Walk, name, next_name):
    leg = charge_at_fixed_stretch(name, w.membrane, w.stretch, w.displacement, np.zeros(np.size(w.stretch)))
    w.displacement = np.zeros(np.size(w.stretch))
    return leg


#: the quasi-static form of every kind of the vocabulary
LEGS = {V.STRETCH: _stretch, V.PRIME: _prime, V.OPEN_UNTIL_LIMIT: _open_until_limit, V.ALONG_EDGE: _along_edge,
        V.RELAX_OPEN: _relax_open, V.RELAX_AT_VOLTAGE: _relax_at_voltage, V.RELAX_AT_FIELD: _relax_at_field,
        V.RELAX_ON_EDGE: _relax_on_edge, V.DISCHARGE: _discharge}
assert set(LEGS) == set(V.LEG_KINDS)


class Composed(CycleResult):
    """A shape composed from the leg vocabulary: ``leg_kinds`` in order (leg k from state k to state k + 1),
    ``prime_to`` for its PRIME leg; :meth:`reference` gives its reference states."""

    leg_kinds: ClassVar[tuple[str, ...]] = ()
    prime_to: ClassVar[str] = V.PRIME_FROM_SOURCE

    def margin_columns(self, key: str = "c") -> dict:
        """A sweep's margins at a state (c: where the charge is loaded): breakdown E_B/(S E), s1 - s_min, and
        s2 - s_min where lambda2 is clamped."""
        m, s = self.membrane, self.spec
        lam, D = self.stretch[key], self.displacement[key]
        out = {f"states.{key}.breakdown_margin": limits.breakdown_ratio(m, lam, D, s.breakdown_safety),
               f"states.{key}.tension_margin_Pa": limits.tension_margin(m, lam, D, s.min_stress_Pa)}
        if m.loading.clamped:
            out[f"states.{key}.transverse_tension_margin_Pa"] = limits.transverse_tension_margin(m, lam, D,
                                                                                              s.min_stress_Pa)
        return out

    @classmethod
    def reference(cls, membrane: Membrane, spec: CycleSpec, stretch: dict, displacement: dict) -> dict:
        """The reference states' (stretch, displacement), by key, from the cycle's states."""
        return {}

    @classmethod
    def run(cls, membrane: Membrane, spec: CycleSpec, scan_points: int = DEFAULT_SCAN_POINTS) -> "Composed":
        n = batch_size(membrane, spec)
        spec = spec.broadcast(n)
        walk = Walk(membrane, spec, spec.lambda_min, np.zeros(n), cls.prime_to, scan_points, extra={})
        stretch, displacement, legs = {}, {}, []
        for k, kind in enumerate(cls.leg_kinds):
            a, b = cls.states[k], cls.states[(k + 1) % len(cls.states)]
            c = cls.states[(k + 2) % len(cls.states)]
            stretch[a.key], displacement[a.key] = walk.stretch * np.ones(n), walk.displacement * np.ones(n)
            legs.append(LEGS[kind](walk, f"{a.label}->{b.label}", f"{b.label}->{c.label}"))
        for key, (lam, D) in cls.reference(membrane, spec, stretch, displacement).items():
            stretch[key], displacement[key] = lam * np.ones(n), D * np.ones(n)
        return cls(membrane, spec, stretch, displacement, tuple(legs), **walk.extra)
