"""The `excite` command: design an exciting trajectory for identification, write it as a cycle."""

from __future__ import annotations

import math
import os

import numpy as np

from backhoe.cli.common import dumps, table
from backhoe.errors import InputError
from backhoe.identify.excitation import RAMP_TIME, design_excitation
from backhoe.machines import load_machine


def _joint_values(name, values, machine):
    """A flag's 1 or n values [deg...] as a float or an (n,) array in radians; None if absent."""
    if values is None:
        return None
    if len(values) not in (1, machine.n):
        raise InputError(
            f"`--{name}` expects 1 or {machine.n} values ({', '.join(machine.joint_names)}); "
            f"got {len(values)}"
        )
    arr = np.radians(np.array(values, dtype=float))
    return float(arr[0]) if arr.size == 1 else arr


def _summary(machine, exc) -> dict:
    lim = exc.limits
    return {
        "success": exc.success,
        "condition": exc.condition,
        "condition_start": exc.condition_start,
        "condition_naive": exc.condition_naive,
        "naive_limit_ratio": exc.naive_limit_ratio,
        "condition_multisine": exc.condition_multisine,
        "condition_dense": exc.condition_dense,
        "within_limits": exc.within_limits,
        "pressure_ratio": exc.pressure_ratio,
        "pump_flow_share": exc.pump_flow_share,
        "converged": exc.converged,
        "message": exc.message,
        "iterations": exc.iterations,
        "evaluations": exc.evaluations,
        "seconds": exc.seconds,
        "harmonics": int(exc.a.shape[1]),
        "base_frequency": exc.base_frequency_hz,
        "periods": exc.periods,
        "duration": exc.periods / exc.base_frequency_hz,
        "joints": [
            {
                "joint": name,
                "range_used": np.degrees([lim.lower[j], lim.upper[j]]).tolist(),
                "reached": np.degrees(exc.ranges[j]).tolist(),
                "rate_limit": math.degrees(lim.rate[j]),
                "peak_rate": math.degrees(exc.peak_rate[j]),
                "acceleration_limit": math.degrees(lim.acceleration[j]),
                "peak_acceleration": math.degrees(exc.peak_acceleration[j]),
                "limits_from": lim.sources[j],
            }
            for j, name in enumerate(machine.joint_names)
        ],
        "units": {"range_used": "deg", "reached": "deg", "rate_limit": "deg/s",
                  "peak_rate": "deg/s", "acceleration_limit": "deg/s^2",
                  "peak_acceleration": "deg/s^2", "base_frequency": "Hz", "duration": "s",
                  "seconds": "s", "pressure_ratio": "1 (highest pressure / relief)",
                  "pump_flow_share": "1 (peak flow / pump flow)",
                  "naive_limit_ratio": "1 (peak rate or acceleration / limit)"},
    }  # fmt: skip


def _write(path, exc, machine, name, header: str):
    text = exc.cycle_toml(name, joint_names=machine.joint_names, header=header)
    try:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as err:
        raise InputError(f"`--out` {path!r}: cannot be written ({err.strerror})") from None


def _print(machine, out, path):
    print(
        f"success: {'yes' if out['success'] else 'NO'} (converged: {out['converged']}, "
        f"within limits: {out['within_limits']}"
        + (
            ""
            if out["pressure_ratio"] is None
            else f", pressure / relief {out['pressure_ratio']:.3f}"
        )
        + (
            ""
            if out["pump_flow_share"] is None
            else f", pump flow share {out['pump_flow_share']:.3f}"
        )
        + ")"
    )
    print(
        f"cond(Y_b) = {out['condition']:.4g} at the optimiser's samples "
        f"({out['condition_dense']:.4g} over the whole cycle); start guess {out['condition_start']:.4g}, "
        f"naive multi-sine of the same amplitude {out['condition_naive']:.4g} (its peak rate or "
        f"acceleration {out['naive_limit_ratio']:.3g} x the limit; scaled into the limits "
        f"{out['condition_multisine']:.4g})"
    )
    print(
        f"{out['harmonics']} harmonics of {out['base_frequency']} Hz, {out['periods']} periods "
        f"({out['duration']:.4g} s); SLSQP: {out['iterations']} iterations, "
        f"{out['evaluations']} evaluations, {out['seconds']:.2f} s ({out['message']})"
    )
    rows = [
        [j["joint"], "{:.2f} .. {:.2f}".format(*j["range_used"]),
         "{:.2f} .. {:.2f}".format(*j["reached"]), f"{j['peak_rate']:.2f} / {j['rate_limit']:.2f}",
         f"{j['peak_acceleration']:.2f} / {j['acceleration_limit']:.2f}"]
        for j in out["joints"]
    ]  # fmt: skip
    print(
        table(
            ["joint", "range used [deg]", "reached [deg]", "rate / limit [deg/s]",
             "accel / limit [deg/s^2]"], rows,
        )
    )  # fmt: skip
    for j in out["joints"]:
        print(f"{j['joint']} limits: {j['limits_from']}")
    print(f"wrote {os.path.normpath(path)}")


def cmd_excite(args) -> int:
    machine = load_machine(args.machine)
    exc = design_excitation(
        machine,
        harmonics=args.harmonics,
        base_frequency_hz=args.base_frequency,
        periods=args.periods,
        samples=args.samples,
        seed=args.seed,
        starts=args.starts,
        max_iterations=args.max_iterations,
        margin_deg=args.margin,
        rate_limit=_joint_values("rate-limit", args.rate_limit, machine),
        acceleration_limit=_joint_values("accel-limit", args.accel_limit, machine),
        friction=args.friction,
    )
    out = _summary(machine, exc)
    header = (
        f"Excitation for machine '{machine.name}', designed by `backhoe excite` (seed {args.seed}).\n"
        f"cond(Y_b) = {exc.condition:.6g} (start guess {exc.condition_start:.6g}, naive "
        f"multi-sine {exc.condition_naive:.6g}); success: {exc.success}"
    )
    _write(args.out, exc, machine, args.name, header)
    if args.json:
        print(dumps(out))
    else:
        _print(machine, out, args.out)
    return 0 if exc.success else 3  # as simulate and identify: it ran, the design did not hold


def add_parsers(sub) -> None:
    """Add the 'excite' command to the subparsers `sub`."""
    ex = sub.add_parser(
        "excite",
        help="design an exciting trajectory for identification (Fourier series minimising "
        "cond of the base regressor) and write it as a cycle file",
    )
    ex.add_argument("--machine", required=True, help="preset name or machine TOML file")
    ex.add_argument("--out", required=True, help="the cycle file to write (TOML)")
    ex.add_argument("--name", default="excitation", help="the cycle's name (default excitation)")
    ex.add_argument(
        "--harmonics", type=int, default=5, help="harmonics per joint, >= 2 (default 5)"
    )
    ex.add_argument(
        "--base-frequency", type=float, default=0.1, help="base frequency [Hz] (default 0.1)"
    )
    ex.add_argument("--periods", type=int, default=2, help="periods the cycle plays (default 2)")
    ex.add_argument(
        "--samples", type=int, default=100, help="instants per period in cond(Y_b) (default 100)"
    )
    ex.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    ex.add_argument(
        "--starts", type=int, default=3,
        help="random SLSQP starts beside the multi-sine one (default 3)",
    )  # fmt: skip
    ex.add_argument(
        "--max-iterations", type=int, default=200, help="SLSQP iterations per start (default 200)"
    )
    ex.add_argument(
        "--margin", type=float, default=3.0,
        help="kept from each end of the stroke-derived joint range [deg] (default 3)",
    )  # fmt: skip
    ex.add_argument(
        "--rate-limit", type=float, nargs="+", metavar="DEG_S",
        help="largest joint rate [deg/s], 1 or one per joint (default: each cylinder fed a "
        "third of the pump flow; needed for a swing joint or a machine without a circuit)",
    )  # fmt: skip
    ex.add_argument(
        "--accel-limit", type=float, nargs="+", metavar="DEG_S2",
        help=f"largest joint acceleration [deg/s^2], 1 or one per joint (default: rate limit / "
        f"{RAMP_TIME} s)",
    )  # fmt: skip
    ex.add_argument(
        "--friction", choices=["joint", "cylinder"], help="add the regressor's friction columns"
    )
    ex.add_argument("--json", action="store_true", help="print the summary as JSON")
    ex.set_defaults(func=cmd_excite)
