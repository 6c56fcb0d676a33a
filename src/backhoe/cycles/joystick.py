"""Spool logs ("joystick logs"): spool commands per valve function over time, for driving the
hydraulic simulation open loop, as an operator drives the machine (issue 12 §3).

A log holds samples ``t`` (N,) [s] and ``spool`` (N, n) [-] in [-1, 1] for n functions named in
machine order (``swing`` first when present, then ``boom``, ``arm``, ``bucket``). A positive
spool position extends the cylinder (P->A and B->T open). Between samples the command is
interpolated linearly; before the first sample and after the last it is held.

Files are TOML (one array per function beside ``t``) or CSV (a header row ``t,boom,arm,bucket``
with any subset of the functions in any order, then rows of numbers); both are read into the
same pydantic schema, so their errors read alike. See docs/simulation.md, "Spool logs".
"""

from __future__ import annotations

import bisect
import csv
import io
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, ValidationError, model_validator

from backhoe.errors import InputError, short_path, short_repr, validation_message
from backhoe.model.base import StrictModel
from backhoe.model.files import read_text_path, read_toml_path
from backhoe.model.machine import Machine

__all__ = ["SpoolLog", "load_spool_log", "SPOOL_FUNCTIONS", "MAX_SPOOL_LOG_BYTES"]

# machine order, as backhoe.model.spec.JOINT_NAMES and the circuit's valves
SPOOL_FUNCTIONS = ("swing", "boom", "arm", "bucket")

# A 10-minute log at 100 Hz with four functions is about 2 MB of CSV; 8 MiB leaves room for
# longer or more precise logs and keeps a mistaken path (an image, a core dump) from being parsed.
MAX_SPOOL_LOG_BYTES = 8 << 20

_META = ("name", "description")
Spool = Annotated[float, Field(ge=-1, le=1, allow_inf_nan=False)]
Time = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class SpoolLogSpec(StrictModel):
    """A spool log file: ``t`` [s] and a spool column [-] per function."""

    name: str = ""
    description: str = ""
    t: Annotated[list[Time], Field(min_length=1)] = Field(description="sample times [s]")
    swing: list[Spool] | None = None
    boom: list[Spool] | None = None
    arm: list[Spool] | None = None
    bucket: list[Spool] | None = None

    @model_validator(mode="after")
    def _columns_agree(self):
        given = [f for f in SPOOL_FUNCTIONS if getattr(self, f) is not None]
        if not given:
            raise ValueError(f"no spool column; give at least one of {', '.join(SPOOL_FUNCTIONS)}")
        for f in given:
            if len(getattr(self, f)) != len(self.t):
                raise ValueError(
                    f"`{f}` has {len(getattr(self, f))} samples; `t` has {len(self.t)}"
                )
        _check_increasing(np.asarray(self.t), ValueError)
        return self


def _check_increasing(t: np.ndarray, error) -> None:
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise error(
            f"`t` must increase strictly; t[{i}] = {float(t[i])!r} s follows "
            f"t[{i - 1}] = {float(t[i - 1])!r} s"
        )


@dataclass(frozen=True, eq=False)
class SpoolLog:
    """Spool commands per function over time, interpolated linearly and held at the ends.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s], strictly increasing, ``t[0] >= 0``.
    spool : ndarray, shape (N, n)
        Spool positions [-] in [-1, 1], column j for ``functions[j]``; x > 0 extends the
        cylinder (P->A and B->T open), x < 0 retracts it, 0 is the closed centre.
    functions : tuple of str
        The n function names in machine order (``swing`` first when present, then ``boom``,
        ``arm``, ``bucket``); a log may give any subset.
    name : str
        The log's name (the file's ``name``, else the file's stem).
    source : str
        Where the log came from: the file's shortened path, ``"<dict>"`` or ``"<arrays>"``.
    description : str
        Free text from the file.
    """

    t: np.ndarray
    spool: np.ndarray
    functions: tuple[str, ...]
    name: str = ""
    source: str = "<arrays>"
    description: str = ""

    def __post_init__(self):
        label = self._label()
        functions = _check_functions(self.functions, label, "functions")
        t = _float_array(self.t, "t", label)
        spool = _float_array(self.spool, "spool", label)
        if t.ndim != 1 or t.size == 0:
            raise InputError(f"{label}: `t` must have shape (N,) with N >= 1; got {t.shape}")
        if spool.shape != (t.size, len(functions)):
            raise InputError(
                f"{label}: `spool` must have shape (N, n) = {(t.size, len(functions))} "
                f"(N samples, n functions {functions}); got {spool.shape}"
            )
        if not np.isfinite(t).all() or t[0] < 0:
            raise InputError(
                f"{label}: `t` must be finite and start at >= 0 s; got {short_repr(t)}"
            )
        _check_increasing(t, lambda msg: InputError(f"{label}: {msg}"))
        bad = ~(np.abs(spool) <= 1)  # NaN too
        if bad.any():
            i, j = (int(k) for k in np.argwhere(bad)[0])
            raise InputError(
                f"{label}: `{functions[j]}[{i}]` = {float(spool[i, j])!r}: a spool position must be a "
                "finite number in [-1, 1] [-]"
            )
        t.flags.writeable = spool.flags.writeable = False
        object.__setattr__(self, "functions", functions)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "spool", spool)

    @property
    def duration(self) -> float:
        """The last sample time [s]."""
        return float(self.t[-1])

    def __call__(self, t, q=None, qd=None, ref=None) -> np.ndarray:
        """The spool commands at time `t` (the simulator's controller signature).

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Time [s]; before ``self.t[0]`` the first sample is held, after ``self.duration``
            the last.
        q : array_like, shape (n_joints,) or (B, n_joints), or None
            Joint angles [rad]; only their batch size B is used (an open-loop command).
        qd : array_like or None
            Joint rates [rad/s]; ignored.
        ref : tuple or None
            The reference (q_ref, qd_ref, qdd_ref); ignored.

        Returns
        -------
        ndarray, shape (n,), (B, n) or (T, n)
            Spool positions [-] in [-1, 1] in the order of ``functions``: (n,) for a scalar `t`,
            the same row repeated B times when `q` has B rows, (T, n) for T times.
        """
        if isinstance(t, float | int | np.floating | np.integer) and not isinstance(t, bool):
            if not math.isfinite(t):
                raise InputError(f"spool log time `t` must be a finite time [s]; got {t!r}")
            u = self._row(float(t))  # the simulator's call, once per stage: no array overhead
            return np.repeat(u[None], np.shape(q)[0], axis=0) if np.ndim(q) == 2 else u
        times = np.asarray(t, dtype=float) if _is_real(t) else None
        if times is None or times.ndim > 1 or not np.isfinite(times).all():
            raise InputError(f"spool log time `t` must be a finite time [s]; got {short_repr(t)}")
        if times.ndim == 0:
            return self(float(times), q)
        if np.ndim(q) == 2:
            raise InputError("spool log: give a scalar `t` with a batch of `q`")
        return self._at(times)

    def _row(self, time: float) -> np.ndarray:
        """(n,) commands [-] at one time [s]; the scalar twin of :meth:`_at`."""
        t, x = self.t, self.spool
        i = bisect.bisect_right(t, time)  # t[i - 1] <= time < t[i]
        if i == 0 or i == t.size:
            return x[min(i, t.size - 1)].copy()
        w = (time - t[i - 1]) / (t[i] - t[i - 1])
        a, b = x[i - 1], x[i]
        return np.minimum(np.maximum((1.0 - w) * a + w * b, np.minimum(a, b)), np.maximum(a, b))

    def _at(self, times: np.ndarray) -> np.ndarray:
        """(T, n) commands [-] at the (T,) times [s]."""
        t, x = self.t, self.spool
        if t.size == 1:
            return np.repeat(x, times.size, axis=0)
        hi = np.clip(np.searchsorted(t, times, side="right"), 1, t.size - 1)
        lo = hi - 1
        w = np.clip((times - t[lo]) / (t[hi] - t[lo]), 0.0, 1.0)[:, None]
        a, b = x[lo], x[hi]
        # exact at both samples (w = 0, 1); rounding can step an ulp outside [a, b] between them
        return np.clip((1.0 - w) * a + w * b, np.minimum(a, b), np.maximum(a, b))

    def for_machine(self, machine) -> SpoolLog:
        """This log with one column per joint of `machine`, in the machine's order.

        A function the log omits is held at 0 (its valve closed) for the whole log. A function
        the machine does not have (``swing`` on a 3-joint machine, or on a machine whose
        circuit has no swing valve) is an error.

        Parameters
        ----------
        machine : Machine
            The machine to drive; its ``joint_names`` give the columns (boom, arm, bucket; or
            swing, boom, arm, bucket).

        Returns
        -------
        SpoolLog
            ``functions == machine.joint_names`` and ``spool`` of shape (N, machine.n) [-].
        """
        if not isinstance(machine, Machine):
            raise InputError(
                f"machine must be a Machine (backhoe.load_machine); got {type(machine).__name__}"
            )
        expected = tuple(machine.joint_names)
        where = f"machine '{machine.name}' ({machine.n} joints)"
        circuit = machine.circuit
        if (
            "swing" in self.functions
            and "swing" in expected
            and circuit is not None
            and circuit.swing_valve is None
        ):
            raise InputError(
                f"{self._label()}: function 'swing' has no valve on {where} "
                "(its circuit has no `valves.swing`)"
            )
        return self._conform(expected, where)

    def _conform(self, expected: tuple[str, ...], where: str) -> SpoolLog:
        unknown = [f for f in self.functions if f not in expected]
        if unknown:
            raise InputError(
                f"{self._label()}: function {unknown[0]!r} is not on {where}; "
                f"expected {', '.join(expected)}"
            )
        if self.functions == expected:
            return self
        spool = np.zeros((self.t.size, len(expected)))
        for j, f in enumerate(self.functions):
            spool[:, expected.index(f)] = self.spool[:, j]
        return replace(self, spool=spool, functions=expected)

    def _label(self) -> str:
        return f"spool log '{self.name}'" if self.name else "spool log"


def _is_real(x) -> bool:
    """True for a number or a rectangular array of them (booleans and strings are not)."""
    if isinstance(x, str | bytes):
        return False
    try:
        return np.asarray(x).dtype.kind in "iuf"
    except (ValueError, TypeError):  # ragged nesting
        return False


def _float_array(value, field: str, label: str) -> np.ndarray:
    if not _is_real(value):
        raise InputError(f"{label}: `{field}` must be real numbers; got {short_repr(value)}")
    return np.array(value, dtype=float)  # a copy: the log is frozen


def _check_functions(functions, label: str, field: str) -> tuple[str, ...]:
    if isinstance(functions, str) or not all(isinstance(f, str) for f in functions):
        raise InputError(
            f"{label}: `{field}` must be a tuple of names; got {short_repr(functions)}"
        )
    functions = tuple(functions)
    unknown = [f for f in functions if f not in SPOOL_FUNCTIONS]
    if unknown:
        raise InputError(
            f"{label}: `{field}` names unknown function {unknown[0]!r}; "
            f"expected {', '.join(SPOOL_FUNCTIONS)}"
        )
    ordered = tuple(f for f in SPOOL_FUNCTIONS if f in functions)
    if not functions or functions != ordered or len(set(functions)) != len(functions):
        raise InputError(
            f"{label}: `{field}` = {functions} must name distinct functions in machine order "
            f"({', '.join(SPOOL_FUNCTIONS)}), at least one"
        )
    return functions


# --- loading -------------------------------------------------------------------------------


def load_spool_log(source, *, functions=None) -> SpoolLog:
    """A spool log from a .toml or .csv file, a parsed TOML table, or a SpoolLog.

    Parameters
    ----------
    source : str, path, dict or SpoolLog
        A path to a ``.toml`` file (``t = [...]`` [s] and an array per function [-]) or a
        ``.csv`` file (header ``t,boom,arm,bucket``, any subset of the functions in any order,
        then one row of numbers per sample); a dict of the TOML's fields; or a SpoolLog.
        At most :data:`MAX_SPOOL_LOG_BYTES` bytes for a file.
    functions : tuple of str or None
        The columns the result must have, in machine order (e.g. ``machine.joint_names``); a
        function the log omits is then held at 0, one it has beyond these is an error. None
        keeps the log's own functions.

    Returns
    -------
    SpoolLog
        Times [s] and spool positions [-], functions in machine order.
    """
    if isinstance(source, SpoolLog):
        log = source
    elif isinstance(source, dict):
        log = _spool_log_from_dict(source, source="<dict>")
    elif isinstance(source, (str, os.PathLike)):
        log = _read_file(source)
    else:
        raise InputError(
            "spool log must be a path to a .toml or .csv file, a dict or a SpoolLog; got "
            f"{type(source).__name__} {short_repr(source)}"
        )
    if functions is None:
        return log
    expected = _check_functions(functions, "load_spool_log", "functions")
    return log._conform(expected, f"the requested functions {expected}")


def _spool_log_from_dict(data: dict, *, source: str = "<dict>", name: str = "") -> SpoolLog:
    """Validate a parsed spool log (TOML table or CSV columns) into a SpoolLog.

    Parameters
    ----------
    data : dict
        ``t`` [s], one list per function [-], optionally ``name`` and ``description``.
    source : str
        Where the data came from, named in error messages.
    name : str
        The name to use when `data` has none (a file's stem).

    Returns
    -------
    SpoolLog
    """
    known = (*_META, "t", *SPOOL_FUNCTIONS)
    for key in data:
        if key not in known:
            raise InputError(
                f"{source}: `{short_repr(key)[1:-1]}` is not a known field; expected `t` and "
                f"spool columns {', '.join(SPOOL_FUNCTIONS)} (optional: {', '.join(_META)})"
            )
    try:
        spec = SpoolLogSpec.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None
    given = tuple(f for f in SPOOL_FUNCTIONS if getattr(spec, f) is not None)
    return SpoolLog(
        t=np.array(spec.t, dtype=float),
        spool=np.column_stack([getattr(spec, f) for f in given]),
        functions=given,
        name=spec.name or name,
        source=source,
        description=spec.description,
    )


def _read_file(path) -> SpoolLog:
    source = short_path(os.fspath(path)) or "''"
    suffix = Path(path).suffix.lower()
    if suffix not in (".toml", ".csv"):
        raise InputError(
            f"{source}: a spool log must be a .toml or .csv file; got {short_repr(suffix or '')}"
        )
    stem = Path(path).stem
    if suffix == ".toml":
        data = read_toml_path(
            path, source=source, kind="spool log", error=InputError, limit=MAX_SPOOL_LOG_BYTES
        )
    else:
        text = read_text_path(
            path, source=source, kind="spool log", form="CSV", error=InputError,
            limit=MAX_SPOOL_LOG_BYTES,
        )  # fmt: skip
        data = _csv_columns(text, source)
    return _spool_log_from_dict(data, source=source, name=stem)


def _csv_columns(text: str, source: str) -> dict[str, list[float]]:
    """{column: values} of a spool-log CSV: a header row naming `t` and functions, then rows
    of numbers (blank lines skipped); InputError naming the line and column otherwise.

    Parameters
    ----------
    text : str
        The CSV text.
    source : str
        Where the text came from, named in error messages.

    Returns
    -------
    dict
        Column name -> list of floats (``t`` [s], spool positions [-]), in the header's order.
    """
    reader = csv.reader(io.StringIO(text))
    rows = [(reader.line_num, row) for row in reader if any(c.strip() for c in row)]
    if not rows:
        raise InputError(f"{source}: empty; expected a header row such as t,boom,arm,bucket")
    header = [c.strip() for c in rows[0][1]]
    known = ("t", *SPOOL_FUNCTIONS)
    for col in header:
        if col not in known:
            raise InputError(
                f"{source}: column {short_repr(col)} is not known; expected `t` and any of "
                f"{', '.join(SPOOL_FUNCTIONS)}"
            )
    if len(set(header)) != len(header):
        dup = next(c for c in header if header.count(c) > 1)
        raise InputError(f"{source}: column `{dup}` appears twice in the header")
    if "t" not in header:
        raise InputError(f"{source}: the header {header} has no `t` column (time [s])")
    if len(rows) == 1:
        raise InputError(f"{source}: no data rows after the header; expected rows of numbers")
    columns: dict[str, list[float]] = {c: [] for c in header}
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(
                f"{source}: line {line} has {len(row)} values; the header has {len(header)} columns"
            )
        for col, cell in zip(header, row, strict=True):
            try:
                columns[col].append(float(cell))
            except ValueError:
                raise InputError(
                    f"{source}: line {line}, column `{col}` = {short_repr(cell)}: expected a number"
                ) from None
    return columns
