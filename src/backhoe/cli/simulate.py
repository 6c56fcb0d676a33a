"""``backhoe simulate``: forward simulation of a cycle under a controller, or a passive run.

Wired into :func:`backhoe.cli.main.build_parser` with ``add_parsers(sub)``. Parses, calls
:func:`backhoe.simulate`, prints; no physics here. Degrees appear only with ``--deg`` (passive
initial state) and are converted at once. Bad input raises :class:`~backhoe.errors.InputError`
(one line; ``backhoe.cli.main`` prints it and exits with status 2).

Exit status: 0 when the run succeeded (``result.success``: integrated, tracked within
``--tracking-tolerance``, off the relief limits and the end-stops); 1 when the integration
failed (non-finite state, solver failure, blow-up); 3 when it integrated but another check
failed; 2 on bad input. The JSON or summary is printed in every case but 2, and leads with the
verdict.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from backhoe.cli.common import floats, out_dir, progress
from backhoe.control import CONTROLLERS
from backhoe.errors import InputError
from backhoe.machines import load_machine
from backhoe.model.files import read_toml_path
from backhoe.report import simulation as simreport
from backhoe.sim.setup import (
    MAX_GAINS_BYTES,
    MAX_NUMPY_STEPS,
    MAX_SAMPLES,
    cycle_duration_bound,
)
from backhoe.sim.simulate import INTEGRATORS, TRACKING_TOLERANCE, simulate

__all__ = ["add_parsers", "cmd_simulate"]

_GAIN_KEYS = ("kp", "kd", "ki", "swing_kp", "swing_kd")


def add_parsers(sub) -> None:
    """Add the ``simulate`` subcommand to an argparse subparsers object; returns its parser."""

    s = sub.add_parser(
        "simulate", help="forward simulation of a cycle under a controller, or a passive run"
    )
    s.add_argument("--machine", required=True, help="preset name (e.g. mini-backhoe) or TOML file")
    s.add_argument("--cycle", help="built-in cycle (e.g. paper-dig) or TOML cycle file to follow")
    s.add_argument(
        "--controller",
        choices=CONTROLLERS,
        help="control law (default computed-torque; not with --passive)",
    )
    s.add_argument(
        "--passive",
        action="store_true",
        help="no actuator torque: free motion from --q0/--qd0 over --duration",
    )
    s.add_argument("--duration", type=float, help="passive run: simulated time [s]")
    s.add_argument(
        "--q0",
        type=float,
        nargs="+",
        help="initial joint angles (rad; deg with --deg); default the cycle's start",
    )
    s.add_argument(
        "--qd0", type=float, nargs="+", help="initial joint rates (rad/s; deg/s with --deg)"
    )
    s.add_argument("--deg", action="store_true", help="--q0/--qd0 are in degrees")
    s.add_argument("--soil", help="soil preset (e.g. loam) or TOML file; needs --terrain")
    s.add_argument(
        "--soil-model",
        default=None,
        choices=["mckyes", "balovnev", "zelenin"],
        help="with --soil (default mckyes)",
    )
    s.add_argument("--terrain", help="with --soil: 'flat:H' or 'profile:x0,y0,x1,y1,...' [m]")
    s.add_argument("--integrator", default="rk4", choices=INTEGRATORS)
    s.add_argument(
        "--dt", type=float, default=1e-3, help="control and output step [s] (default 0.001)"
    )
    for name, what in (
        ("kp", "proportional"),
        ("kd", "derivative"),
        ("ki", "integral (cylinder-pid)"),
    ):
        s.add_argument(
            f"--{name}",
            type=float,
            nargs="+",
            help=f"{what} gain: one value or one per joint (per cylinder for cylinder-pid)",
        )
    s.add_argument("--gains", help="TOML file with gains kp, kd, ki (the flags override it)")
    s.add_argument(
        "--mass-error",
        type=float,
        default=0.0,
        metavar="KG",
        help="the controller's model has the bucket heavier by KG (at its centre of mass)",
    )
    s.add_argument(
        "--noise",
        type=float,
        default=0.0,
        metavar="STD",
        help="measurement noise std on q [rad] and qd [rad/s] seen by the controller",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of the noise, >= 0 (default 0)")
    s.add_argument(
        "--tracking-tolerance",
        type=float,
        default=math.degrees(TRACKING_TOLERANCE),
        metavar="DEG",
        help="largest |q_ref - q| [deg] a successful run may show (default 1)",
    )
    s.add_argument("--no-force-limits", action="store_true", help="no relief-pressure force limits")
    s.add_argument("--no-end-stops", action="store_true", help="no stroke end-stops")
    s.add_argument(
        "--no-cycle-loads", action="store_true", help="ignore the cycle's constant tip loads"
    )
    s.add_argument("--out", help="folder for the CSV time series and the figures")
    s.add_argument("--json", action="store_true", help="print the time series as one JSON object")
    s.set_defaults(func=cmd_simulate)
    return s


def _finite(name, value, positive=False):
    if value is None:
        return
    if not math.isfinite(value) or (positive and value <= 0):
        need = "a positive number" if positive else "a finite number"
        raise InputError(f"`--{name}` must be {need}; got {value}")


def _vector(name, values, n, machine, scale=1.0):
    return floats(name, values, n, machine.name, machine.joint_names) * scale


def _gains_file(path) -> dict:
    p = Path(path)
    data = read_toml_path(p, source=f"`--gains` file {str(p)!r}", kind="gains", error=InputError,
                          limit=MAX_GAINS_BYTES)  # fmt: skip
    unknown = sorted(set(data) - set(_GAIN_KEYS))
    if unknown:
        raise InputError(
            f"`--gains` file {str(p)!r}: unknown key(s) {unknown}; expected {', '.join(_GAIN_KEYS)}"
        )
    out = {}
    for k, v in data.items():
        vals = v if isinstance(v, list) else [v]
        if not vals or not all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in vals
        ):
            raise InputError(
                f"`--gains` file {str(p)!r}: `{k}` must be a number or a list of numbers; got {v!r}"
            )
        out[k] = [float(x) for x in vals]
    return out


def _gains(args, controller, machine):
    """The gains dict for make_controller (None for the defaults), checked for length."""
    gains = _gains_file(args.gains) if args.gains else {}
    for k in ("kp", "kd", "ki"):
        if getattr(args, k) is not None:
            gains[k] = list(getattr(args, k))
    if not gains:
        return None
    if controller == "cylinder-pid":
        size, unit = 3, "cylinder: boom, arm, bucket"
    else:
        size, unit = machine.n, f"joint: {', '.join(machine.joint_names)}"
    for k, v in gains.items():
        if k in ("swing_kp", "swing_kd"):
            if controller != "cylinder-pid" or len(v) != 1:
                raise InputError(f"gain `{k}` is one number for the cylinder-pid controller only")
            gains[k] = v[0]
            continue
        if k == "ki" and controller != "cylinder-pid":
            raise InputError(
                f"gain `ki` applies to the cylinder-pid controller only; got controller {controller!r}"
            )
        if len(v) not in (1, size):
            raise InputError(
                f"gain `{k}` expects 1 value or {size} (one per {unit}) for controller "
                f"{controller!r}; got {len(v)}"
            )
        if not all(math.isfinite(x) and x >= 0 for x in v):
            raise InputError(f"gain `{k}` must be finite and >= 0; got {v}")
        gains[k] = v[0] if len(v) == 1 else np.array(v)
    return gains


def _heavier_bucket(machine, kg: float):
    """The machine with kg added to the bucket link's mass at its centre of mass."""
    mass = np.array(machine.mass, dtype=float)
    mass[-1] += kg
    if mass[-1] <= 0:
        raise InputError(
            f"`--mass-error` {kg:g} kg leaves the controller's bucket with mass {mass[-1]:g} kg; "
            f"it must stay > 0 (the bucket link is {machine.mass[-1]:g} kg)"
        )
    return machine.replace(mass=mass)


def cmd_simulate(args) -> int:

    machine = load_machine(args.machine)
    n = machine.n
    _finite("dt", args.dt, positive=True)
    _finite("duration", args.duration, positive=True)
    _finite("mass-error", args.mass_error)
    _finite("noise", args.noise)
    _finite("tracking-tolerance", args.tracking_tolerance, positive=True)
    if args.seed < 0:
        raise InputError(f"`--seed` must be >= 0; got {args.seed}")
    if args.noise < 0:
        raise InputError(f"`--noise` must be >= 0 (a standard deviation); got {args.noise}")
    if args.terrain and not args.soil:
        raise InputError("`--terrain` goes with `--soil` (a soil preset or TOML file)")
    if args.soil and not args.terrain:
        raise InputError("`--soil` needs `--terrain` (e.g. 'flat:-0.6')")
    scale = math.pi / 180 if args.deg else 1.0
    q0 = None if args.q0 is None else _vector("q0", args.q0, n, machine, scale)
    qd0 = None if args.qd0 is None else _vector("qd0", args.qd0, n, machine, scale)
    if args.deg and q0 is None and qd0 is None:
        raise InputError("`--deg` applies to `--q0`/`--qd0`; none given")

    if args.passive:
        if args.cycle:
            raise InputError("`--passive` runs without a cycle; drop `--cycle` (or `--passive`)")
        if args.controller:
            raise InputError("`--passive` applies no control; drop `--controller`")
        ctrl_flags = [
            f"--{k.replace('_', '-')}"
            for k in ("kp", "kd", "ki", "gains")
            if getattr(args, k) is not None
        ]
        if args.mass_error:
            ctrl_flags.append("--mass-error")
        if args.noise:
            ctrl_flags.append("--noise")
        if ctrl_flags:
            raise InputError(f"{', '.join(ctrl_flags)} tune a controller; a passive run has none")
        if args.duration is None:
            raise InputError("a passive run needs `--duration` [s]")
        if q0 is None:
            raise InputError(f"a passive run needs `--q0` ({', '.join(machine.joint_names)})")
        controller = None
    else:
        if not args.cycle:
            raise InputError(
                "state a cycle to follow (`--cycle paper-dig`) or ask for a passive run "
                "(`--passive --duration S --q0 ...`)"
            )
        if args.duration is not None:
            raise InputError("`--duration` is for passive runs; a cycle sets its own duration")
        controller = args.controller or "computed-torque"
    _sample_count(machine, args)
    gains = None if controller is None else _gains(args, controller, machine)
    model = _heavier_bucket(machine, args.mass_error) if args.mass_error else None

    result = simulate(
        machine,
        args.cycle if controller else None,
        controller=controller,
        soil=args.soil,
        dt=args.dt,
        integrator=args.integrator,
        gains=gains,
        model=model,
        noise=args.noise,
        seed=args.seed,
        soil_model=args.soil_model,
        terrain=args.terrain,
        q0=q0,
        qd0=qd0,
        duration=args.duration,
        force_limits=not args.no_force_limits,
        end_stops=not args.no_end_stops,
        cycle_loads=not args.no_cycle_loads,
        tracking_tolerance=math.radians(args.tracking_tolerance),
    )
    cycle_name = args.cycle if controller else None
    files = []
    if args.out:
        out = out_dir(args.out)
        steps = 1 + (2 if controller is None else 3) + (result.cylinder_force is not None)
        with progress(steps, "report") as bar:
            files = [simreport.write_sim_csv(result, machine, out / "simulation.csv")]
            bar("csv")
            files += simreport.write_sim_figures(
                result, machine, out, progress=bar, cycle_name=cycle_name, controller=controller
            )
    if args.json:
        doc = simreport.sim_json(result, machine, cycle_name, controller)
        print(json.dumps(doc, allow_nan=False))
    else:
        what = f"cycle '{cycle_name}' under {controller}" if controller else "passive"
        verdict, rest = simreport.sim_summary(result, machine).split("\n", 1)
        print(verdict)  # what went wrong comes first
        print(f"{what}, integrator {args.integrator}, dt {args.dt:g} s")
        print(rest)
        if files:
            print(f"\nReport written to {Path(args.out).resolve()}/:")
            for f in files:
                print(f"  {Path(f).name}")
    if result.success:
        return 0
    return 3 if np.all(result.outcomes.integration_ok) else 1


def _sample_count(machine, args) -> None:
    """Refuse a run whose output would exceed MAX_SAMPLES, naming the flags to change."""
    if args.passive:
        T, what, limit = args.duration, f"`--duration` {args.duration:g} s", MAX_NUMPY_STEPS
    else:
        T, what = cycle_duration_bound(machine, args.cycle), f"cycle {args.cycle!r}"
        limit = MAX_SAMPLES
    if T / args.dt > limit:
        raise InputError(
            f"{what} at `--dt` {args.dt:g} s asks for {T / args.dt:.3g} samples; the limit is "
            f"{limit:.3g}: raise `--dt`"
            + (" or shorten `--duration`" if args.passive else " or shorten the cycle")
        )
