"""Validating a config table, with pydantic's errors reworded as one line naming the key and what is wrong."""

from __future__ import annotations

import difflib
from typing import get_args

from pydantic import BaseModel, ValidationError

from ..errors import ConfigError
from .fields import short
from .schema import DegConfig, MaterialConfig, parameter_names


def _known_keys(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names valid at location loc (all but the last element) of the config tree."""
    current = model
    for part in loc[:-1]:
        field = current.model_fields.get(part) if isinstance(part, str) else None
        if field is None:
            return []
        ann = field.annotation
        models = [a for a in (ann, *get_args(ann)) if isinstance(a, type) and issubclass(a, BaseModel)]
        if not models:  # also inside X | None
            return []
        current = models[0]
    known = [k for k in current.model_fields if k != "parameters"]
    if current is MaterialConfig:
        known += sorted(parameter_names())
    return known


def _describe(error: dict) -> str:
    loc = tuple(error["loc"])
    key = ".".join(str(p) for p in loc) if loc else "(top level)"
    kind = error["type"]
    if kind == "extra_forbidden":
        known = _known_keys(DegConfig, loc)
        close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.5)
        shown = ", ".join(known[:8]) + (", ..." if len(known) > 8 else "")
        hint = f" (did you mean {close[0]}?)" if close else (f" (valid keys: {shown})" if known else "")
        return f"{key}: unknown key{hint}"
    if kind == "missing":
        return f"{key}: missing"
    if kind == "literal_error":
        expected = error.get("ctx", {}).get("expected", "")
        return f"{key}: {short(error['input'])} is not one of {expected}"
    msg = error["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
        # model-level checks name their own key, relative to the table they validate
        if loc and msg.split(" ")[0].endswith(":"):
            return f"{key}.{msg}" if key != "(top level)" else msg
        if not loc:
            return msg
    if kind in ("float_parsing", "float_type", "list_type", "string_type", "tuple_type", "too_short",
                "int_type", "bool_type", "model_type", "dict_type"):
        return f"{key}: {msg.lower()}, got {short(error['input'])}"
    return f"{key}: {msg}"


def describe_errors(exc: ValidationError) -> str:
    # An unknown key first: a misspelt key also makes its correct name "missing".
    errors = sorted(exc.errors(), key=lambda e: e["type"] != "extra_forbidden")
    # Union types (e.g. mu: number or list) report one error per branch: keep the most telling one.
    seen, lines = set(), []
    for e in errors:
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and ("[" in p or p in ("list", "float"))))
        e = dict(e, loc=loc)
        if loc in seen:
            continue
        seen.add(loc)
        lines.append(_describe(e))
    more = f" (and {len(lines) - 1} more problem{'s' if len(lines) > 2 else ''})" if len(lines) > 1 else ""
    first = lines[0] if len(lines[0]) <= 180 else lines[0][:177] + "..."
    return first + more


def parse_config(data: dict, source: str = "<config>") -> DegConfig:
    """Validate a config dict (a material preset expanded); raise ConfigError with one line
    ``source: key: problem``."""
    from ..presets import apply_preset

    data = apply_preset(data, source)
    try:
        return DegConfig.model_validate(data)
    except RecursionError:
        raise ConfigError(f"{source}: values nested too deeply", "values nested too deeply") from None
    except ValidationError as exc:
        detail = describe_errors(exc)
        raise ConfigError(f"{source}: {detail}", detail) from None
