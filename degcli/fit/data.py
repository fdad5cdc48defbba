"""Reading test data from CSV: named columns, units in the header, one clear error per bad cell.

A header cell is ``name`` or ``name_UNIT`` (``stress_kPa``, ``field_MV_per_m``,
``capacitance_pF``); ``_per_`` stands for ``/``. Lines starting with ``#`` are comments.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import ConfigError
from ..units import UnitError, parse_quantity, range_problem


class DataError(ConfigError):
    """Bad test data; ``str()`` is one line naming the file, the row and the column."""


@dataclass(frozen=True)
class Column:
    name: str
    unit: str
    values: np.ndarray  # SI


def split_header(header: str) -> tuple[str, str]:
    header = header.strip()
    if "_" in header:
        base, unit = header.split("_", 1)
        return base.lower(), unit.replace("_per_", "/").replace("^", "**")
    return header.lower(), ""


def read_columns(path, wanted: dict[str, str], optional: dict[str, str] | None = None):
    """Read the columns ``wanted`` (base name -> dimension) from a CSV file (or a pandas DataFrame whose
    columns are named as a header's cells), converted to SI.

    A column named without a unit is taken as SI. Other columns are ignored; ``optional``
    columns are read when present. Returns (columns by base name, file line number of each row).
    """
    optional = optional or {}
    wanted_all = {**wanted, **optional}
    if hasattr(path, "to_csv"):  # a pandas DataFrame: its columns named as a header's cells, read as its CSV
        text, path = path.to_csv(index=False, na_rep="nan"), "the DataFrame"
    else:
        path = Path(path)
        text = _read_text(path)
    return _parse(path, text, wanted, wanted_all)


def _read_text(path: Path) -> str:
    from ..files import read_user_text

    return read_user_text(path, "CSV file", "CSV", DataError)


def _parse(path, text: str, wanted: dict, wanted_all: dict):
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines()) if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise DataError(f"{path}: no data (only comments or blank lines)")
    rows = list(csv.reader([line for _, line in lines]))
    header, body = rows[0], rows[1:]
    line_no = [n for n, _ in lines][1:]
    found = {}
    for j, cell in enumerate(header):
        base, unit = split_header(cell)
        if base in wanted_all:
            if base in found:
                raise DataError(f"{path}: two columns for {base!r} ({header[found[base][0]]!r} and {cell!r})")
            found[base] = (j, unit)
    for k, row in enumerate(body):  # (a row with more cells than the header: its values belong to no column)
        if len(row) > len(header) and any(cell.strip() for cell in row[len(header):]):
            raise DataError(f"{path}: line {line_no[k]} has {len(row)} cells, the header {len(header)}")
    missing = [w for w in wanted if w not in found]
    if missing:
        raise DataError(f"{path}: no column {missing[0]!r} (the header has: {', '.join(h.strip() for h in header)})")
    out = {}
    for base, (j, unit) in found.items():
        dim = wanted_all[base]
        scale = 1.0
        if unit:
            try:
                scale = parse_quantity(f"1 {unit}", dim)
            except UnitError:
                raise DataError(f"{path}: column {header[j].strip()!r}: {unit!r} is not a unit of {dim}") from None
        vals = np.empty(len(body))
        for k, row in enumerate(body):
            cell = row[j].strip() if j < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                raise DataError(f"{path}: line {line_no[k]}, column {header[j].strip()!r}: "
                                f"{cell!r} is not a number") from None
            if not math.isfinite(v):
                raise DataError(f"{path}: line {line_no[k]}, column {header[j].strip()!r}: {cell!r} is not a finite number")
            vals[k] = v * scale
            problem = range_problem(vals[k], dim)
            if problem:
                raise DataError(f"{path}: line {line_no[k]}, column {header[j].strip()!r}: {problem}")
        out[base] = Column(base, unit, vals)
    if not body:
        raise DataError(f"{path}: a header but no data rows")
    return out, np.array(line_no)


def require_points(path, n: int, p: int, what: str):
    if n <= p:
        raise DataError(f"{path}: {n} data points cannot determine {p} parameters of {what} (need more than {p})")


def require_spread(path, values, what: str):
    """DataError when every value is the same: a fit needs a range of them."""
    v = np.asarray(values, float)
    if v.size and np.ptp(v) <= 1e-12 * max(abs(float(v.max())), 1e-300):
        raise DataError(f"{path}: every {what} value is {v[0]:.6g}; a fit needs data over a range of {what} values")
