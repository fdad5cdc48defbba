"""Cycle shapes: the Cycle interface (``base``) and one module per shape, composed from ``core.legs``.

Adding a shape is adding one module with a :class:`CycleResult` subclass decorated with
:func:`register_shape`, and importing it here.
"""

from .base import SHAPES, CycleResult, CycleSpec, State, batch_size, register_shape, run_cycle, unregister_shape
from .seed import SeedCycle, run_seed_cycle
from . import constant_charge, constant_field, constant_voltage, envelope  # noqa: F401  (register the shapes)

__all__ = ["SHAPES", "CycleResult", "CycleSpec", "State", "SeedCycle", "batch_size", "register_shape",
           "run_cycle", "run_seed_cycle", "unregister_shape"]
