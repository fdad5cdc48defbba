"""Values with units: a plain number is SI; a string such as "40 mm" is converted with pint.

pint is imported only when a string needs it (it costs ~0.4 s to load).
"""

from __future__ import annotations

from functools import lru_cache

#: Dimension name -> SI unit that the core uses.
SI_UNITS = {
    "length": "m",
    "pressure": "Pa",
    "voltage": "V",
    "permittivity": "F/m",
    "electric field": "V/m",
    "density": "kg/m^3",
    "force": "N",
    "capacitance": "F",
    "area": "m^2",
    "dimensionless": "",
}


class UnitError(ValueError):
    """A value that is not a number or a quantity of the expected dimension."""


@lru_cache(maxsize=1)
def _registry():
    import pint

    return pint.UnitRegistry()


def parse_quantity(value, dimension: str) -> float:
    """Convert ``value`` (number in SI, or a string with units) to a float in the SI unit of ``dimension``."""
    if isinstance(value, str):
        return _parse_string(value, dimension)
    return _parse(value, dimension)


@lru_cache(maxsize=1024)
def _parse_string(value: str, dimension: str) -> float:
    return _parse(value, dimension)  # strings recur (units of every design of a sweep): parse once


def _parse(value, dimension: str) -> float:
    if isinstance(value, bool):
        raise UnitError(f"expected a number or a value with units, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise UnitError(f"expected a number or a value with units, got {value!r}")
    text = value.strip()
    try:
        return float(text)  # a bare number in a string: SI, like a plain number
    except ValueError:
        pass
    ureg = _registry()
    import pint

    try:
        q = ureg.Quantity(text)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError, ValueError,
            AttributeError, TypeError, SyntaxError, KeyError) as exc:
        detail = f": {exc}" if isinstance(exc, pint.errors.UndefinedUnitError) else ""
        raise UnitError(f"{value!r} is not a number or a quantity with known units{detail}") from None
    if not hasattr(q, "magnitude") or not hasattr(q, "to"):
        raise UnitError(f"{value!r} is not a quantity")
    try:
        out = q.to(SI_UNITS[dimension]).magnitude
    except pint.errors.DimensionalityError:
        article = "an" if dimension[0] in "aeiou" else "a"
        raise UnitError(f"{value!r} is not {article} {dimension}") from None
    return float(out)
