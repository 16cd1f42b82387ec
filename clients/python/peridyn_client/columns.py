"""Column tables: a pandas ``DataFrame`` when pandas is installed, otherwise :class:`Columns`
(a dict of column name to NumPy array when NumPy is installed, else to list).

Every column's unit is in its name, the way the server's CSV headers write it
(``pull_force_N``, ``time_s``, ``delta_y_mm``); :func:`unit_of` reads it back, and the result
carries the units as ``.attrs["units"]`` (DataFrame) or ``.units`` (:class:`Columns`).
"""

from __future__ import annotations

import math
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

# Name suffix -> unit, longest first so that `_m_per_s` wins over `_s`.
_UNIT_SUFFIXES = [
    ("_m_per_s", "m/s"),
    ("_deg", "deg"),
    ("_mm", "mm"),
    ("_Pa", "Pa"),
    ("_N", "N"),
    ("_m", "m"),
    ("_s", "s"),
]

FORMATS = ("auto", "pandas", "numpy", "lists")


def unit_of(column: str) -> str:
    """The unit a column name carries in its suffix (``""`` for counts, indices and ratios)."""
    for suffix, unit in _UNIT_SUFFIXES:
        if column.endswith(suffix) and len(column) > len(suffix):
            return unit
    return ""


class Columns(Dict[str, Any]):
    """Columns by name, in order, with their units (``units``) and anything else the server
    said about the table (``meta``: e.g. ``pending`` rows of a study table)."""

    def __init__(
        self,
        columns: Mapping[str, Any],
        units: Mapping[str, str],
        meta: Optional[Mapping[str, Any]] = None,
    ) -> None:
        super().__init__(columns)
        self.units: Dict[str, str] = dict(units)
        self.meta: Dict[str, Any] = dict(meta or {})

    @property
    def row_count(self) -> int:
        return len(next(iter(self.values()))) if self else 0

    def rows(self) -> List[Dict[str, Any]]:
        """The table as one dict per row."""
        names = list(self.keys())
        return [{n: _plain(self[n][i]) for n in names} for i in range(self.row_count)]


def _plain(value: Any) -> Any:
    # NumPy scalars back to Python numbers, so that rows() compare and serialise plainly.
    item = getattr(value, "item", None)
    return item() if callable(item) else value


def _numeric(values: Sequence[Any]) -> bool:
    return all(
        v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values
    )


def resolve_format(wanted: str) -> str:
    """The format a table is built in: what the caller asked for, or for ``auto`` the richest
    library installed."""
    if wanted not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {wanted!r}")
    if wanted != "auto":
        return wanted
    for name in ("pandas", "numpy"):
        try:
            __import__(name)
            return name
        except ImportError:
            continue
    return "lists"


def build(
    names: Sequence[str],
    columns: Mapping[str, List[Any]],
    fmt: str = "auto",
    meta: Optional[Mapping[str, Any]] = None,
) -> Any:
    """Make the table in the chosen format. Numeric columns hold floats or ints; a ``null`` in
    one (the server's word for not finite) becomes NaN in NumPy and pandas, None in lists."""
    fmt = resolve_format(fmt)
    units = {n: unit_of(n) for n in names}
    if fmt == "lists":
        return Columns({n: list(columns[n]) for n in names}, units, meta)
    import numpy as np

    arrays: Dict[str, Any] = {}
    for n in names:
        values = columns[n]
        if _numeric(values) and values:
            if all(isinstance(v, int) for v in values):
                arrays[n] = np.asarray(values, dtype=np.int64)
            else:
                arrays[n] = np.asarray([math.nan if v is None else v for v in values], dtype=float)
        else:
            arrays[n] = np.asarray(values, dtype=object)
    if fmt == "numpy":
        return Columns(arrays, units, meta)
    import pandas as pd

    frame = pd.DataFrame({n: arrays[n] for n in names}, columns=list(names))
    frame.attrs["units"] = units
    frame.attrs.update(dict(meta or {}))
    return frame


def from_rows(names: Sequence[str], rows: Iterable[Sequence[Any]]) -> Dict[str, List[Any]]:
    """Rows (lists in column order) to columns."""
    columns: Dict[str, List[Any]] = {n: [] for n in names}
    for row in rows:
        for n, v in zip(names, row):
            columns[n].append(v)
    return columns
