"""Unit-aware config values: the quantity marker (dimension, "unset" value, whether it is a design
parameter, valid magnitudes) and the annotated types the schema is written in."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Annotated

from pydantic import BaseModel, BeforeValidator, ConfigDict

from ..units import UnitError, parse_quantity, range_problem

VACUUM_PERMITTIVITY_F_PER_M = 8.8541878128e-12


@dataclass(frozen=True)
class Dim:
    """Marks a config value as a quantity: its dimension (a key of units.SI_UNITS), the SI value
    that stands for "unset" in the core, whether it is a design parameter (sweeps, replace), and the
    magnitudes it may have (default: its dimension's, ``units.VALID_MAGNITUDES``). A list of them is a
    parameter per element (``material.viscoelastic.shear_moduli.0``).

    read: the attribute of its table the parameter's SI value is read from, when not the value itself (one
    value said two ways: ``permittivity_F_per_m``, ``frequency_Hz``). loading: the loading mode that alone
    has the parameter, which is then ``unset`` when not given (a pure-shear strip's clamped stretch).
    kinds: the geometries (``[geometry] kind``) that have the parameter, which is then ``unset`` when not
    given (a diaphragm's prestretch); None: every geometry. when_given: a parameter only when the config
    gives it (a pressure that stands for a stretch)."""

    dimension: str
    unset: float = math.nan
    parameter: bool = True
    valid: tuple[float, float] | None = None
    read: str | None = None
    loading: str | None = None
    kinds: tuple[str, ...] | None = None
    when_given: bool = False


def si_validator(dimension: str, valid=None):
    def convert(value):
        if isinstance(value, list):
            return [convert(v) for v in value]
        try:
            x = parse_quantity(value, dimension)
        except UnitError as exc:
            raise ValueError(str(exc)) from None
        problem = range_problem(x, dimension, valid)
        if problem:
            raise ValueError(problem)
        return x

    return BeforeValidator(convert)


def quantity(dimension: str, **dim):
    """A float config value of a dimension: a plain number (SI) or a string with units."""
    return Annotated[float, Dim(dimension, **dim), si_validator(dimension, dim.get("valid"))]


#: the stretches a film may be given (an elastomer breaks long before 100)
STRETCH_RANGE = (1e-2, 100.0)

Length = quantity("length")
Pressure = quantity("pressure")
Voltage = quantity("voltage")
Permittivity = quantity("permittivity")
Density = quantity("density")
Number = quantity("dimensionless")
Stretch = quantity("dimensionless", valid=STRETCH_RANGE)
SafetyFactor = quantity("dimensionless", valid=(1e-9, 1e3))
Time = quantity("time")
Frequency = quantity("frequency")
Conductivity = quantity("conductivity")
ElectricField = quantity("electric field")
Fraction = quantity("dimensionless", valid=(1e-6, 1.0))

#: the most viscoelastic branches a film may have
MAX_BRANCHES = 12


@functools.cache  # a schema's markers do not change: read once per field
def field_dim(model: type[BaseModel], name: str) -> Dim | None:
    """The Dim marker of a config field (also inside ``X | None``), or None when it is not a quantity."""
    import typing

    field = model.model_fields[name]
    found = [m for m in field.metadata if isinstance(m, Dim)]
    todo = [field.annotation]
    while todo and not found:
        ann = todo.pop()
        found = [m for m in getattr(ann, "__metadata__", ()) if isinstance(m, Dim)]
        todo += list(typing.get_args(ann))
    return found[0] if found else None


class Strict(BaseModel):
    """A config table: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid")


def short(value, limit: int = 40) -> str:
    """A value as a message shows it: its repr, cut in the middle when long."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 10] + "..." + text[-6:]
