"""Writing a table of named, equal-length columns as CSV or Parquet, by the path's suffix.

One writer for every table the project writes from plain columns (a design sweep's rows, a
synthetic identification log): CSV cells are exact (a float as its ``repr``, None empty), and
Parquet needs pyarrow (the extra ``backhoe[parquet]``), imported only when asked for.
"""

from __future__ import annotations

import csv
from pathlib import Path

from backhoe.errors import InputError, short_repr

__all__ = ["write_table", "cell"]


def cell(v) -> str:
    """A CSV cell: empty for None, a float's ``repr`` (it reads back to the same float)."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_table(path, columns: dict[str, list], *, field: str) -> Path:
    """Write `columns` (name -> list of values, all of one length) to `path`, ``.csv`` or
    ``.parquet``, creating its folder; `field` names the path argument in the one-line
    InputError of a wrong suffix, a missing pyarrow or a path the OS refuses."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet"):
        raise InputError(
            f"`{field}` {short_repr(str(path))} must end in .csv or .parquet; got {suffix or 'none'}"
        )
    if suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise InputError(
                "writing Parquet needs pyarrow: pip install 'backhoe[parquet]' (or use .csv)"
            ) from None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".parquet":
            pq.write_table(pa.table(columns), path)
        else:
            with path.open("w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(list(columns))
                w.writerows(zip(*(map(cell, col) for col in columns.values()), strict=True))
    except OSError as err:
        raise InputError(
            f"`{field}` {short_repr(str(path))} cannot be written ({err.strerror})"
        ) from None
    return path
