"""Cycle shapes: the Cycle interface (``base``), the leg vocabulary (``vocabulary``) and its two runners
(``quasi_static``, ``in_time``), and one module per shape, composed from the vocabulary.

Adding a shape is adding one module with a :class:`CycleResult` subclass (a ``Composed`` one declares its
legs) decorated with :func:`register_shape`, and importing it here. The engine in time is imported when
first needed (:func:`rate_shapes`, :func:`shape_class`): a start that runs no cycle in time does not pay for it.
"""

from .base import SHAPES, CycleResult, CycleSpec, State, batch_size, register_shape, runs_in_time, unregister_shape
from .seed import SeedCycle, run_seed_cycle
from . import constant_charge, constant_field, constant_voltage, envelope  # noqa: F401  (register the shapes)
from .run import rate_shapes, run_cycle, shape_class

__all__ = ["SHAPES", "rate_shapes", "CycleResult", "CycleSpec", "State", "SeedCycle", "batch_size",
           "register_shape", "run_cycle", "run_seed_cycle", "runs_in_time", "shape_class", "unregister_shape"]
