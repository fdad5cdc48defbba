"""Which engine computes a shape for a batch, and the call that runs it: the quasi-static engine for an
elastic film, the engine in time (``cycles.in_time``, imported on first use) for a film that dissipates."""

from __future__ import annotations

from ..membrane import Membrane
from .base import SHAPES, CycleResult, CycleSpec, runs_in_time


def rate_shapes() -> dict[str, type[CycleResult]]:
    """The registered shapes that run in time, as their forms in time, by name."""
    from .in_time import in_time_form, runs_in_time_declared

    return {name: in_time_form(cls) for name, cls in SHAPES.items() if runs_in_time_declared(cls)}


def shape_class(membrane: Membrane, spec: CycleSpec, shape: str = "seed") -> type[CycleResult]:
    """The class that computes a shape for a batch: its form in time when the film dissipates."""
    if runs_in_time(membrane, spec):
        shapes = rate_shapes()
        if shape not in shapes:
            raise ValueError(f"the {shape} cycle has no rate-dependent form (shapes run in time: "
                             f"{', '.join(shapes)})")
        return shapes[shape]
    return SHAPES[shape]


def run_cycle(membrane: Membrane, spec: CycleSpec, shape: str = "seed") -> CycleResult:
    """Compute a cycle of a registered shape for every design of a batch (in time when the film
    dissipates, see :func:`~degcli.core.cycles.base.runs_in_time`)."""
    return shape_class(membrane, spec, shape).run(membrane, spec)
