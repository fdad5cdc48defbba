"""Values with units: a plain number is SI; a string such as "40 mm" is converted with pint.

pint is imported only when a string needs it, without the scipy and dask integrations it would load, and
its parsed registry is cached on disk (see :func:`_registry`).
"""

from __future__ import annotations

import math
import re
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
    "time": "s",
    "frequency": "Hz",
    "conductivity": "S/m",
    "dimensionless": "",
}


#: The magnitudes a value of a dimension may have [SI]: (smallest, largest); zero is allowed besides
#: (a sign, or positivity, is for each key to check). Generous, physically meaningful bounds: values
#: outside them are typos, and would overflow the computation.
VALID_MAGNITUDES = {
    "length": (1e-9, 1e3),
    "pressure": (1e-6, 1e12),
    "voltage": (1e-3, 1e9),
    "permittivity": (1e-13, 1e-6),
    "electric field": (1.0, 1e12),
    "density": (1e-1, 1e5),
    "force": (1e-9, 1e9),
    "capacitance": (1e-18, 1.0),
    "area": (1e-18, 1e6),
    "time": (1e-9, 1e12),
    "frequency": (1e-12, 1e9),
    "conductivity": (1e-30, 1e8),
    "dimensionless": (1e-9, 1e9),
}


def range_problem(x: float, dimension: str, valid: tuple[float, float] | None = None) -> str | None:
    """Why x [SI] is outside the valid magnitudes of its dimension (or of ``valid``), or None."""
    lo, hi = valid or VALID_MAGNITUDES[dimension]
    if x == 0 or lo <= abs(x) <= hi:
        return None
    unit = SI_UNITS[dimension]
    return f"{x:g}{' ' + unit if unit else ''} is outside the valid range ({lo:g} to {hi:g}{' ' + unit if unit else ''})"


class UnitError(ValueError):
    """A value that is not a number or a quantity of the expected dimension."""


@lru_cache(maxsize=1)
def _registry():
    pint = _import_pint()
    try:
        # the parsed definitions are cached on disk: ~20 ms instead of ~200 ms from the second start on
        return pint.UnitRegistry(cache_folder=":auto:")
    except Exception:  # no writable cache folder: parse the definitions every time
        return pint.UnitRegistry()


def _import_pint():
    """pint, imported without the optional integrations it would load when they are installed: it imports
    scipy and dask at import time (over a second with dask), and deg uses neither through pint."""
    import sys

    if "pint" in sys.modules:
        return sys.modules["pint"]
    import importlib.util

    blocked = [name for name in ("scipy",) if name not in sys.modules]
    original = importlib.util.find_spec

    def find_spec(name, package=None):
        return None if name == "dask" or name.startswith("dask.") else original(name, package)

    for name in blocked:
        sys.modules[name] = None  # "import scipy" inside pint raises ImportError: pint runs without it
    importlib.util.find_spec = find_spec
    try:
        import pint
    finally:
        importlib.util.find_spec = original
        for name in blocked:
            if sys.modules.get(name, 0) is None:
                del sys.modules[name]
    return pint


def parse_quantity(value, dimension: str) -> float:
    """Convert ``value`` (number in SI, or a string with units) to a float in the SI unit of ``dimension``."""
    if isinstance(value, str):
        return _parse_string(value, dimension)
    return _parse(value, dimension)


@lru_cache(maxsize=1024)
def _parse_string(value: str, dimension: str) -> float:
    return _parse(value, dimension)  # strings recur (units of every design of a sweep): parse once


_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_NAME = r"[A-Za-z_\u00b5\u03bc\u03a9\u00b0\u03b5][A-Za-z0-9_\u00b5\u03bc\u03a9\u00b0\u03b5]*"
_POWER = r"(?:\s*(?:\^|\*\*)\s*[+-]?\d+|[\u207a\u207b]?[\u2070\u00b9\u00b2\u00b3\u2074-\u2079]+)?"
_ATOM = _NAME + _POWER  # a unit name (mm, kPa, epsilon_0) with an integer power (^3, **-3, ³, ⁻³)
#: one number, then optionally one unit: names joined by *, /, a middle dot or spaces, each with an
#: optional integer power ("40 mm", "960 kg/m^3", "4.8e-11 F/m", "1e-14 S/m")
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(%|(?:{_ATOM})(?:\s*[*/\u00b7]\s*{_ATOM}|\s+{_ATOM})*)?\s*$")
#: the largest whole number read (beyond it a float would overflow)
LARGEST = 1e300


def _finite(x: float, value) -> float:
    """x, or UnitError when it is not finite (the valid magnitudes are for each key to check, with
    :func:`range_problem`)."""
    if not math.isfinite(x):
        raise UnitError(f"{_show(value)} is not a finite number")
    return x


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:30] + "..." + text[-6:]


def _parse(value, dimension: str) -> float:
    if isinstance(value, bool):
        raise UnitError(f"expected a number or a value with units, got {value!r}")
    if isinstance(value, int):
        try:
            return _finite(float(value), value)
        except OverflowError:
            raise UnitError(f"{_show(value)} is out of range (magnitude above {LARGEST:g})") from None
    if isinstance(value, float):
        return _finite(value, value)
    if not isinstance(value, str):
        raise UnitError(f"expected a number or a value with units, got {_show(value)}")
    if re.match(r"^\s*[+-]?(nan|inf|infinity)\b", value, re.IGNORECASE):
        raise UnitError(f"{_show(value)} is not a finite number")
    match = _QUANTITY.match(value)
    if match is None:
        raise UnitError(f"{_show(value)} is not one number and one unit (e.g. \"40 mm\", \"1.5 kV\")")
    number, unit = match.group(1), match.group(2)
    magnitude = float(number)
    if unit is None:
        return _finite(magnitude, value)  # a bare number in a string: SI, like a plain number
    scale = _scale_to_si(unit, dimension, value)
    return _finite(float(magnitude * scale), value)


def _scale_to_si(unit: str, dimension: str, value) -> float:
    """The factor from ``unit`` to the SI unit of ``dimension``, by pint; remembered on disk (keyed by pint's
    version), so that a start whose units were all seen before does not import pint at all."""
    cache = _scale_cache()
    key = f"{dimension}|{unit}"
    if key in cache:
        return cache[key]
    scale = _pint_scale(unit, dimension, value)
    cache[key] = scale
    _save_scale_cache(cache)
    return scale


@lru_cache(maxsize=1)
def _scale_cache() -> dict:
    import json

    path = _scale_cache_path()
    try:
        data = json.loads(path.read_text(encoding="utf-8")) if path is not None else {}
    except (OSError, ValueError):
        return {}
    scales = data.get("scales") if isinstance(data, dict) else None
    if not isinstance(scales, dict) or data.get("check") != _cache_check(scales):
        return {}  # edited, truncated or from another layout: ignored, and rebuilt from pint as units are seen
    return {k: float(v) for k, v in scales.items() if isinstance(k, str) and isinstance(v, (int, float))}


def _cache_check(scales: dict) -> str:
    """A digest of the cache's content and of the pint version and units it came from: a file that fails it
    is not trusted (a scale changed by hand would change every result silently)."""
    import hashlib
    import json

    path = _scale_cache_path()
    body = json.dumps({"pint": path.name if path is not None else "", "si": SI_UNITS, "scales": scales},
                      sort_keys=True)
    return hashlib.sha256(body.encode("utf-8")).hexdigest()


def _scale_cache_path():
    import os
    from importlib.metadata import PackageNotFoundError, version
    from pathlib import Path

    try:
        pint_version = version("pint")
    except PackageNotFoundError:
        return None
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "deg" / f"unit-scales-pint-{pint_version}.json"


def _save_scale_cache(cache: dict) -> None:
    import json

    path = _scale_cache_path()
    if path is None:
        return
    try:
        from .files import write_text

        write_text(path, json.dumps({"scales": cache, "check": _cache_check(cache)}, sort_keys=True))
    except OSError:
        pass  # no writable cache folder: pint is asked every time


def _pint_scale(unit: str, dimension: str, value) -> float:
    ureg = _registry()
    try:
        factor = ureg.Quantity(1.0, ureg.parse_units(unit.replace("\u00b7", "*")))
    except Exception as exc:  # pint raises many kinds (undefined unit, syntax, tokenizer, assertion)
        pint = _import_pint()

        close = ""
        if isinstance(exc, pint.errors.UndefinedUnitError):
            import difflib

            names = difflib.get_close_matches(unit.split()[0], ["mm", "m", "kPa", "MPa", "Pa", "kV", "V", "MV/m",
                                                                "V/m", "F/m", "kg/m^3", "N", "mm^2"], n=1)
            close = f" (did you mean {names[0]!r}?)" if names else ""
        raise UnitError(f"{_show(value)} is not a number with a known unit: {unit!r} is not a unit{close}") from None
    try:
        return float(factor.to(SI_UNITS[dimension]).magnitude)
    except Exception:
        if dimension == "dimensionless":
            raise UnitError(f"{_show(value)} is not a pure number (a stretch or a ratio has no unit)") from None
        article = "an" if dimension[0] in "aeiou" else "a"
        raise UnitError(f"{_show(value)} is not {article} {dimension}") from None
