"""Machine logs for identification: a CSV or Parquet file and a TOML column map -> SI arrays.

A log holds, per sample, the time, the pose (joint angles, or the boom, arm and bucket cylinder
lengths with the swing as an angle) and the actuator side: chamber pressures (cap and rod of
each cylinder), cylinder forces, or joint torques. The swing joint of a 4-joint machine has no
cylinder and the machine file has no swing motor (no ``[hydraulics.swing]``; the circuit's
swing valve has no motor displacement), so its torque is logged as a torque column.

The column map (TOML, read with pydantic) names each quantity's column and unit; every unit is
converted here, at the edge::

    time = { column = "time_ms", unit = "ms" }
    [angles]                  # one per joint; or [lengths] for boom, arm, bucket
    swing = { column = "slew", unit = "deg" }          # with [lengths]: the swing only
    [lengths]
    boom = { column = "boom_stroke", unit = "mm" }     # ... arm, bucket
    [pressures]               # or [forces] (boom, arm, bucket), or [torques] (every joint)
    boom = { cap = { column = "p1", unit = "bar" }, rod = { column = "p2", unit = "bar" } }
    [torques]
    swing = { column = "swing_torque", unit = "kN m" } # with pressures or forces: the swing only

Units: time s, ms; angle rad, deg; length m, mm; pressure Pa, kPa, bar, MPa (gauge); force N,
kN; torque "N m", "kN m". Without a map, :data:`DEFAULT_COLUMNS` applies: backhoe's own column
names in SI (the names :mod:`backhoe.identify.synthetic` writes), with angles and pressures::

    t_s                                  time [s]
    q_<joint>_rad                        joint angle [rad], joint in machine order
    p_<cylinder>_cap_pa, p_<cylinder>_rod_pa   chamber pressures [Pa gauge]
    tau_swing_nm                         swing torque [N m] (4-joint machines)

Synthetic logs also write ``s_<cylinder>_m`` [m], ``f_<cylinder>_n`` [N] and ``tau_<joint>_nm``
[N m], so a map can pick lengths, forces or torques instead.

Checks (each a one-line InputError naming the column, the value and what was expected): every
mapped column is present (header names are stripped of surrounding blanks; duplicates are an
error), every value finite, at least :data:`MIN_SAMPLES` samples, the time strictly increasing
and uniform (every step within :data:`TIME_TOLERANCE`, relative, of the median step: the zero-
phase filters and central differences assume a constant step), every length within its
cylinder's stroke.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, ValidationError

from backhoe.errors import InputError, short_path, short_repr, validation_message
from backhoe.hydraulics.api import joint_angles_from_cylinders
from backhoe.identify.torques import cylinder_force_from_pressures, joint_torques
from backhoe.model.base import StrictModel
from backhoe.model.files import read_text_path, read_toml_path
from backhoe.model.hydraulics import CYLINDER_NAMES

__all__ = [
    "MachineLog",
    "ColumnMap",
    "read_log",
    "read_column_map",
    "default_column_map",
    "DEFAULT_COLUMNS",
    "UNITS",
    "TIME_TOLERANCE",
    "MIN_SAMPLES",
    "MAX_LOG_BYTES",
]

# SI factor of every accepted unit, per quantity
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3},
    "angle": {"rad": 1.0, "deg": math.pi / 180},
    "length": {"m": 1.0, "mm": 1e-3},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "bar": 1e5, "MPa": 1e6},
    "force": {"N": 1.0, "kN": 1e3},
    "torque": {"N m": 1.0, "kN m": 1e3},
}
# a logger's clock jitter; beyond 1 % a constant-step filter misreads the derivatives
TIME_TOLERANCE = 0.01
# the fewest samples a log can have: three give one central second difference
MIN_SAMPLES = 3
# an hour at 100 Hz with 20 columns of 20 characters is about 150 MB of CSV
MAX_LOG_BYTES = 512 << 20
_SOURCES = ("pressures", "forces", "torques")


def _column(unit_names):
    """A schema for one column: its name in the file and a unit among `unit_names`."""

    class Column(StrictModel):
        column: str = Field(min_length=1, description="the column's name in the log")
        unit: Literal[unit_names]  # type: ignore[valid-type]

    return Column


TimeColumn = _column(tuple(UNITS["time"]))
AngleColumn = _column(tuple(UNITS["angle"]))
LengthColumn = _column(tuple(UNITS["length"]))
PressureColumn = _column(tuple(UNITS["pressure"]))
ForceColumn = _column(tuple(UNITS["force"]))
TorqueColumn = _column(tuple(UNITS["torque"]))


class Chambers(StrictModel):
    cap: PressureColumn
    rod: PressureColumn


class JointColumns(StrictModel):
    swing: AngleColumn | None = None
    boom: AngleColumn | None = None
    arm: AngleColumn | None = None
    bucket: AngleColumn | None = None


class JointTorques(StrictModel):
    swing: TorqueColumn | None = None
    boom: TorqueColumn | None = None
    arm: TorqueColumn | None = None
    bucket: TorqueColumn | None = None


class LengthColumns(StrictModel):
    boom: LengthColumn | None = None
    arm: LengthColumn | None = None
    bucket: LengthColumn | None = None


class PressureColumns(StrictModel):
    boom: Chambers | None = None
    arm: Chambers | None = None
    bucket: Chambers | None = None


class ForceColumns(StrictModel):
    boom: ForceColumn | None = None
    arm: ForceColumn | None = None
    bucket: ForceColumn | None = None


class ColumnMap(StrictModel):
    """Which column of a log holds each quantity, and in which unit (module docstring)."""

    description: str = ""
    time: TimeColumn
    angles: JointColumns = JointColumns()
    lengths: LengthColumns = LengthColumns()
    pressures: PressureColumns = PressureColumns()
    forces: ForceColumns = ForceColumns()
    torques: JointTorques = JointTorques()


def _given(table) -> tuple[str, ...]:
    return tuple(k for k, v in table if v is not None)


def default_column_map(machine) -> ColumnMap:
    """:data:`DEFAULT_COLUMNS` for `machine`: t_s, q_<joint>_rad, p_<cyl>_cap_pa / _rod_pa and,
    with a swing joint, tau_swing_nm (all SI)."""
    spec = {
        "time": {"column": "t_s", "unit": "s"},
        "angles": {j: {"column": f"q_{j}_rad", "unit": "rad"} for j in machine.joint_names},
        "pressures": {
            c: {k: {"column": f"p_{c}_{k}_pa", "unit": "Pa"} for k in ("cap", "rod")}
            for c in CYLINDER_NAMES
        },
    }
    if machine.has_swing:
        spec["torques"] = {"swing": {"column": "tau_swing_nm", "unit": "N m"}}
    return ColumnMap.model_validate(spec)


#: the default map's columns (:func:`default_column_map`), name pattern -> quantity [unit]
DEFAULT_COLUMNS = {
    "t_s": "time [s]",
    "q_<joint>_rad": "joint angle [rad], every joint in machine order",
    "p_<cylinder>_cap_pa": "cap chamber pressure [Pa gauge], boom, arm, bucket",
    "p_<cylinder>_rod_pa": "rod chamber pressure [Pa gauge], boom, arm, bucket",
    "tau_swing_nm": "swing torque [N m], 4-joint machines only",
}


def read_column_map(path) -> ColumnMap:
    """The :class:`ColumnMap` of a TOML file; InputError (one line) if it is not one."""
    source = short_path(os.fspath(path)) or "''"
    data = read_toml_path(path, source=source, kind="column map", error=InputError)
    try:
        return ColumnMap.model_validate(data)
    except ValidationError as err:
        raise InputError(validation_message(err, source)) from None


@dataclass(frozen=True)
class MachineLog:
    """A log in SI, N samples at a constant step.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s], strictly increasing, uniform within :data:`TIME_TOLERANCE`.
    q : ndarray, shape (N, n)
        Joint angles [rad] in the machine's joint coordinates (from cylinder lengths through the
        exact four-bar closure when the log holds lengths).
    tau : ndarray, shape (N, n)
        Actuator joint torques [N m]: tau = (ds/dq)^T f for the cylinder joints, the logged
        torque for the swing (or every joint when the log holds torques).
    source : {"pressures", "forces", "torques"}
        What the log's actuator side held.
    lengths : ndarray, shape (N, 3), or None
        Logged boom, arm, bucket cylinder lengths [m] (None when the log holds angles).
    force : ndarray, shape (N, 3), or None
        Cylinder circuit forces [N], > 0 pushing the pins apart (None for a torque log).
    pressure : ndarray, shape (N, 3, 2), or None
        Chamber pressures [Pa gauge], cap then rod, per cylinder (None unless logged).
    joint_names : tuple of str
        The machine's joints, the order of q's and tau's columns.
    name : str
        Where the log came from (shortened path).
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    source: str
    lengths: np.ndarray | None
    force: np.ndarray | None
    pressure: np.ndarray | None
    joint_names: tuple[str, ...]
    name: str

    @property
    def dt(self) -> float:
        """The sample step [s]: the mean step."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))


def read_log(path, machine, columns=None) -> MachineLog:
    """Read a CSV (``.csv``) or Parquet (``.parquet``, extra 'parquet') log of `machine`.

    Parameters
    ----------
    path : str or Path
        The log file.
    machine : Machine
        The machine the log is of (its joints, cylinders, strokes and areas).
    columns : ColumnMap, str, Path or None
        The column map (a :class:`ColumnMap` or a TOML file); None for
        :func:`default_column_map`.

    Returns
    -------
    MachineLog
        The log in SI (class docstring).
    """
    cmap = _as_map(columns, machine)
    plan = _plan(cmap, machine)
    source = short_path(os.fspath(path)) or "''"
    suffix = Path(path).suffix.lower()
    wanted = list(dict.fromkeys(col for col, _ in plan.values()))
    if suffix == ".csv":
        data = _read_csv(path, source, wanted)
    elif suffix == ".parquet":
        data = _read_parquet(path, source, wanted)
    else:
        raise InputError(
            f"{source}: a log must be a .csv or .parquet file; got {short_repr(suffix or '')}"
        )
    si = {key: data[col] * factor for key, (col, factor) in plan.items()}
    return _assemble(si, plan, machine, source)


def _as_map(columns, machine) -> ColumnMap:
    if columns is None:
        return default_column_map(machine)
    if isinstance(columns, ColumnMap):
        return columns
    if isinstance(columns, str | os.PathLike):
        return read_column_map(columns)
    raise InputError(
        f"`columns` must be a ColumnMap, a TOML path or None; got {type(columns).__name__}"
    )


def _plan(cmap: ColumnMap, machine) -> dict[str, tuple[str, float]]:
    """{quantity key: (column, SI factor)} for the machine; keys "t", "q.<joint>",
    "s.<cyl>", "p.<cyl>.cap", "f.<cyl>", "tau.<joint>"."""
    names, planar = machine.joint_names, machine.joint_names[machine.n - 3 :]
    src = "column map"
    if "swing" not in names:
        for table in ("angles", "torques"):
            if getattr(cmap, table).swing is not None:
                raise InputError(f"{src}: `{table}.swing` is given; the machine has no swing joint")
    angles, lengths = _given(cmap.angles), _given(cmap.lengths)
    plan = {"t": _entry(cmap.time, "time")}
    if lengths:
        machine.require_hydraulics()
        both = [j for j in angles if j != "swing"]
        if both:
            raise InputError(
                f"{src}: both `angles.{both[0]}` and `lengths` are given; give the pose as angles "
                "or as cylinder lengths (with the swing as an angle)"
            )
        need = [("lengths", c) for c in CYLINDER_NAMES] + [("angles", j) for j in names[:-3]]
    else:
        need = [("angles", j) for j in names]
    for table, key in need:
        entry = getattr(getattr(cmap, table), key)
        if entry is None:
            raise InputError(f"{src}: `{table}.{key}` is missing; the pose needs it")
        plan[f"{'s' if table == 'lengths' else 'q'}.{key}"] = _entry(entry, table)
    kind = _torque_source(cmap, machine, src)
    if kind == "pressures":
        for c in CYLINDER_NAMES:
            ch = getattr(cmap.pressures, c)
            plan[f"p.{c}.cap"] = _entry(ch.cap, "pressure")
            plan[f"p.{c}.rod"] = _entry(ch.rod, "pressure")
    elif kind == "forces":
        for c in CYLINDER_NAMES:
            plan[f"f.{c}"] = _entry(getattr(cmap.forces, c), "force")
    torque_joints = planar if kind == "torques" else ()
    for j in (*names[:-3], *torque_joints):
        plan[f"tau.{j}"] = _entry(getattr(cmap.torques, j), "torque")
    return plan


def _torque_source(cmap: ColumnMap, machine, src: str) -> str:
    planar = machine.joint_names[machine.n - 3 :]
    given = {
        "pressures": _given(cmap.pressures),
        "forces": _given(cmap.forces),
        "torques": tuple(j for j in _given(cmap.torques) if j in planar),
    }
    kinds = [k for k in _SOURCES if given[k]]
    if len(kinds) != 1:
        got = " and ".join(f"`{k}`" for k in kinds) or "none"
        raise InputError(
            f"{src}: the actuator side must be one of `pressures`, `forces` or `torques`; got {got}"
        )
    kind = kinds[0]
    need = CYLINDER_NAMES if kind != "torques" else planar
    missing = [c for c in need if c not in given[kind]]
    if missing:
        raise InputError(f"{src}: `{kind}.{missing[0]}` is missing; every cylinder joint needs it")
    if kind != "torques":
        machine.require_hydraulics()
    if machine.has_swing and cmap.torques.swing is None:
        raise InputError(
            f"{src}: `torques.swing` is missing; the swing joint has no cylinder (and the machine "
            "file no swing motor), so its torque must be logged"
        )
    return kind


def _entry(entry, quantity: str) -> tuple[str, float]:
    table = {"angles": "angle", "lengths": "length"}.get(quantity, quantity)
    return entry.column, UNITS[table][entry.unit]


def _read_csv(path, source: str, wanted: list[str]) -> dict[str, np.ndarray]:
    text = read_text_path(
        path, source=source, kind="log", form="CSV", error=InputError, limit=MAX_LOG_BYTES
    )
    first, _, _ = text.partition("\n")
    header = [c.strip() for c in next(csv.reader([first]), [])]
    index = _index(header, wanted, source)
    _check_row_lengths(text, len(header), source)
    cols = [index[c] for c in wanted]
    try:
        with np.errstate(all="ignore"):
            arr = np.loadtxt(
                io.StringIO(text), delimiter=",", skiprows=1, usecols=cols, ndmin=2, dtype=float
            )
    except ValueError:
        _raise_bad_cell(text, header, wanted, index, source)
        raise  # pragma: no cover - _raise_bad_cell always raises
    return {c: np.ascontiguousarray(arr[:, k]) for k, c in enumerate(wanted)}


def _check_row_lengths(text: str, cells: int, source: str) -> None:
    """Every non-blank row has the header's number of cells (a short or long row is a torn
    log, whichever columns it touches)."""
    if '"' in text:  # quoted cells may hold commas: count them the csv module's way
        rows = ((r.line_num, len(row)) for r in [csv.reader(io.StringIO(text))] for row in r if row)
    else:
        rows = (
            (k + 1, line.count(",") + 1) for k, line in enumerate(text.splitlines()) if line.strip()
        )
    for line, count in rows:
        if count != cells:
            raise InputError(f"{source}: line {line} has {count} cells; the header has {cells}")


def _index(header: list[str], wanted: list[str], source: str) -> dict[str, int]:
    seen = {}
    for i, name in enumerate(header):
        if name in seen and name in wanted:
            raise InputError(f"{source}: column {short_repr(name)} appears twice in the header")
        seen.setdefault(name, i)
    for c in wanted:
        if c not in seen:
            shown = ", ".join(header[:8]) + (", ..." if len(header) > 8 else "")
            raise InputError(
                f"{source}: column {short_repr(c)} is missing; the header has {short_repr(shown, 120)}"
            )
    return seen


def _raise_bad_cell(text, header, wanted, index, source):
    """The one-line error for the first cell numpy could not read (or a short row)."""
    reader = csv.reader(io.StringIO(text))
    next(reader, None)
    for row in reader:
        line = reader.line_num
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise InputError(
                f"{source}: line {line} has {len(row)} cells; the header has {len(header)}"
            )
        for c in wanted:
            cell = row[index[c]].strip()
            try:
                float(cell)
            except ValueError:
                raise InputError(
                    f"{source}: line {line}, column {short_repr(c)} = {short_repr(cell)}: "
                    "expected a number"
                ) from None
    raise InputError(f"{source}: not a CSV log numpy can read (a header row, then numbers)")


def _read_parquet(path, source: str, wanted: list[str]) -> dict[str, np.ndarray]:
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError(
            f"{source}: reading Parquet needs pyarrow: pip install 'backhoe[parquet]' (or use .csv)"
        ) from None
    try:
        schema = pq.read_schema(path)
        _index([n.strip() for n in schema.names], wanted, source)
        rename = {n.strip(): n for n in schema.names}
        table = pq.read_table(path, columns=[rename[c] for c in wanted])
    except InputError:
        raise
    except Exception as err:  # noqa: BLE001 - pyarrow's errors (OSError, ArrowInvalid) vary
        raise InputError(
            f"{source}: not a Parquet file pyarrow can read ({short_repr(str(err), 120)})"
        ) from None
    out = {}
    for c in wanted:
        col = table.column(rename[c])
        if col.null_count:
            raise InputError(f"{source}: column {short_repr(c)} has {col.null_count} empty cells")
        try:
            out[c] = np.asarray(col.to_numpy(), dtype=float)
        except (TypeError, ValueError):
            raise InputError(
                f"{source}: column {short_repr(c)} is {col.type}; expected numbers"
            ) from None
    return out


def _assemble(si: dict, plan: dict, machine, source: str) -> MachineLog:
    for key, values in si.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InputError(
                f"{source}: column {short_repr(plan[key][0])} row {int(bad[0])} = "
                f"{values[bad[0]]}: expected a finite number"
            )
    t = si["t"]
    _check_time(t, plan["t"][0], source)
    names, k = machine.joint_names, machine.n - 3
    lengths = None
    if "s.boom" in si:
        lengths = np.column_stack([si[f"s.{c}"] for c in CYLINDER_NAMES])
        _check_strokes(lengths, machine, plan, source)
        swing = si["q.swing"] if k else None
        q = joint_angles_from_cylinders(machine, lengths, swing=swing)
    else:
        q = np.column_stack([si[f"q.{j}"] for j in names])
    pressure = force = None
    if "p.boom.cap" in si:
        pressure = np.stack(
            [np.column_stack([si[f"p.{c}.cap"], si[f"p.{c}.rod"]]) for c in CYLINDER_NAMES], axis=1
        )
        force = cylinder_force_from_pressures(machine, pressure[..., 0], pressure[..., 1])
        kind = "pressures"
    elif "f.boom" in si:
        force = np.column_stack([si[f"f.{c}"] for c in CYLINDER_NAMES])
        kind = "forces"
    else:
        kind = "torques"
    if kind == "torques":
        tau = np.column_stack([si[f"tau.{j}"] for j in names])
    else:
        tau = joint_torques(machine, q, force, swing_torque=si["tau.swing"] if k else None)
    return MachineLog(
        t=t, q=q, tau=tau, source=kind, lengths=lengths, force=force, pressure=pressure,
        joint_names=names, name=source,
    )  # fmt: skip


def _check_time(t: np.ndarray, column: str, source: str) -> None:
    if t.size < MIN_SAMPLES:
        raise InputError(f"{source}: {t.size} samples; a log needs at least {MIN_SAMPLES}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise InputError(
            f"{source}: column {short_repr(column)} row {i + 1} = {t[i + 1]!r} s after "
            f"{t[i]!r} s: expected strictly increasing times"
        )
    step = float(np.median(dt))
    off = np.abs(dt - step) > TIME_TOLERANCE * step
    if np.any(off):
        i = int(np.flatnonzero(off)[0])
        raise InputError(
            f"{source}: column {short_repr(column)} row {i + 1}: step {dt[i]:.6g} s; expected a "
            f"uniform step {step:.6g} s within {TIME_TOLERANCE:.0%} (resample the log)"
        )


def _check_strokes(s: np.ndarray, machine, plan: dict, source: str) -> None:
    for c, cyl in enumerate(machine.hydraulics.cylinders):
        col = s[:, c]
        out = (col < cyl.length_min) | (col > cyl.length_max)
        if np.any(out):
            r = int(np.flatnonzero(out)[0])
            raise InputError(
                f"{source}: column {short_repr(plan[f's.{cyl.name}'][0])} row {r} = "
                f"{col[r]:.6g} m: outside the {cyl.name} cylinder's stroke "
                f"[{cyl.length_min}, {cyl.length_max}] m"
            )
