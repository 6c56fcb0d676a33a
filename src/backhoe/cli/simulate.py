"""``backhoe simulate``: forward simulation of a cycle under a controller, or a passive run.

``--actuation torque`` (the default) drives the joints with ideal torques; ``--actuation
hydraulic`` drives them through the machine's ``[circuit]`` (valve servo on a cycle, a spool log
with ``--spools``, or every spool held at zero with ``--passive``).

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

from backhoe.cli.common import (
    add_soil_arguments,
    check_soil_arguments,
    floats,
    out_dir,
    progress,
)
from backhoe.control import CONTROLLERS
from backhoe.errors import InputError
from backhoe.machines import load_machine
from backhoe.model.files import read_toml_path
from backhoe.report import simulation as simreport
from backhoe.sim.hydraulic import HYDRAULIC_CONTROLLERS, HYDRAULIC_INTEGRATORS, SERVO_GAINS
from backhoe.sim.setup import (
    MAX_GAINS_BYTES,
    MAX_NUMPY_STEPS,
    MAX_SAMPLES,
    cycle_duration_bound,
)
from backhoe.sim.simulate import ACTUATIONS, INTEGRATORS, TRACKING_TOLERANCE, simulate

__all__ = ["add_parsers", "cmd_simulate"]

_GAIN_KEYS = ("kp", "kd", "ki", "swing_kp", "swing_kd")
_SERVO_KEYS = tuple(SERVO_GAINS)  # kp [1/s], kv [1/(m/s)], kx [-]
_ALL_INTEGRATORS = tuple(dict.fromkeys(INTEGRATORS + HYDRAULIC_INTEGRATORS))


def add_parsers(sub) -> None:
    """Add the ``simulate`` subcommand to an argparse subparsers object; returns its parser."""

    s = sub.add_parser(
        "simulate", help="forward simulation of a cycle under a controller, or a passive run"
    )
    s.add_argument("--machine", required=True, help="preset name (e.g. mini-backhoe) or TOML file")
    s.add_argument("--cycle", help="built-in cycle (e.g. paper-dig) or TOML cycle file to follow")
    s.add_argument(
        "--actuation",
        default="torque",
        choices=ACTUATIONS,
        help="torque: ideal joint torques (default); hydraulic: the machine's [circuit] drives "
        "the cylinders",
    )
    s.add_argument(
        "--controller",
        choices=CONTROLLERS + HYDRAULIC_CONTROLLERS,
        help="control law (default computed-torque, or valve-servo with --actuation hydraulic; "
        "not with --passive or --spools)",
    )
    s.add_argument(
        "--spools",
        metavar="FILE",
        help="hydraulic only: drive the valves open loop from a spool log (.toml or .csv); "
        "a --cycle then gives the start pose and the reference; without one the run lasts the "
        "log (or --duration)",
    )
    s.add_argument(
        "--pressure0",
        choices=("static", "tank"),
        help="hydraulic only: chamber pressures at the start, static (hold the start pose "
        "against gravity; default) or tank (zero gauge)",
    )
    s.add_argument(
        "--passive",
        action="store_true",
        help="no actuator torque (hydraulic: every spool held at zero): free motion from "
        "--q0/--qd0 over --duration",
    )
    s.add_argument("--duration", type=float, help="passive or --spools run: simulated time [s]")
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
    add_soil_arguments(s, "soil preset (e.g. loam) or TOML file; needs --terrain")
    s.add_argument(
        "--integrator",
        default=None,
        choices=_ALL_INTEGRATORS,
        help="default rk4 (torque) or ros2 (hydraulic); ros2 is for hydraulic runs only",
    )
    s.add_argument(
        "--dt", type=float, default=1e-3, help="control and output step [s] (default 0.001)"
    )
    for name, what in (
        ("kp", "proportional (valve-servo: position loop [1/s])"),
        ("kd", "derivative"),
        ("ki", "integral (cylinder-pid)"),
        ("kv", "valve-servo velocity [1/(m/s)]"),
        ("kx", "valve-servo spool-position feedback [-]"),
    ):
        s.add_argument(
            f"--{name}",
            type=float,
            nargs="+",
            help=f"{what} gain: one value or one per joint (per cylinder for cylinder-pid "
            "and valve-servo)",
        )
    s.add_argument(
        "--gains",
        help="TOML file with gains kp, kd, ki (valve-servo: kp, kv, kx; the flags override it)",
    )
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


def _gains_file(path, keys) -> dict:
    p = Path(path)
    data = read_toml_path(p, source=f"`--gains` file {str(p)!r}", kind="gains", error=InputError,
                          limit=MAX_GAINS_BYTES)  # fmt: skip
    unknown = sorted(set(data) - set(keys))
    if unknown:
        raise InputError(
            f"`--gains` file {str(p)!r}: unknown key(s) {unknown}; expected {', '.join(keys)}"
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
    servo = controller in HYDRAULIC_CONTROLLERS
    keys = _SERVO_KEYS if servo else _GAIN_KEYS
    gains = _gains_file(args.gains, keys) if args.gains else {}
    for k in ("kp", "kd", "ki", "kv", "kx"):
        if getattr(args, k) is not None:
            if k not in keys:
                raise InputError(
                    f"`--{k}` is not a gain of controller {controller!r}; its gains are "
                    f"{', '.join(k for k in keys if not k.startswith('swing'))}"
                )
            gains[k] = list(getattr(args, k))
    if not gains:
        return None
    if controller == "cylinder-pid" or servo:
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


def _initial_state(args, machine):
    """(q0, qd0) [rad, rad/s] from the flags (None when not given), after the common checks."""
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
    check_soil_arguments(args, terrain_required=True)
    scale = math.pi / 180 if args.deg else 1.0
    q0 = None if args.q0 is None else _vector("q0", args.q0, n, machine, scale)
    qd0 = None if args.qd0 is None else _vector("qd0", args.qd0, n, machine, scale)
    if args.deg and q0 is None and qd0 is None:
        raise InputError("`--deg` applies to `--q0`/`--qd0`; none given")
    return q0, qd0


def _tuning_flags(args) -> list[str]:
    flags = [
        f"--{k}" for k in ("kp", "kd", "ki", "kv", "kx", "gains") if getattr(args, k) is not None
    ]
    if args.mass_error:
        flags.append("--mass-error")
    if args.noise:
        flags.append("--noise")
    return flags


def _hydraulic_flags(args) -> None:
    """Refuse the flags of one actuation given with the other."""
    if args.actuation == "hydraulic":
        for flag, given in (("--mass-error", args.mass_error), ("--noise", args.noise)):
            if given:
                raise InputError(
                    f"`{flag}` is for --actuation torque (the valve servo has no model of the "
                    "machine and the hydraulic run no measurement noise)"
                )
        return
    if args.controller in HYDRAULIC_CONTROLLERS:
        raise InputError(
            f"`--controller {args.controller}` commands spools: it needs `--actuation hydraulic`"
        )
    for flag, given in (("--spools", args.spools), ("--pressure0", args.pressure0)):
        if given:
            raise InputError(
                f"`{flag}` drives or starts the circuit: it needs `--actuation hydraulic`"
            )
    if args.integrator in HYDRAULIC_INTEGRATORS and args.integrator not in INTEGRATORS:
        raise InputError(
            f"`--integrator {args.integrator}` is for --actuation hydraulic; torque runs take "
            f"{', '.join(INTEGRATORS)}"
        )


def _controller(args, machine, q0):
    """(controller, cycle) for simulate: None/None passive; a spool-log path with --spools."""
    if args.passive:
        if args.cycle:
            raise InputError("`--passive` runs without a cycle; drop `--cycle` (or `--passive`)")
        if args.controller or args.spools:
            raise InputError(
                f"`--passive` applies no control; drop `--{'controller' if args.controller else 'spools'}`"
            )
        flags = _tuning_flags(args)
        if flags:
            raise InputError(f"{', '.join(flags)} tune a controller; a passive run has none")
        if args.duration is None:
            raise InputError("a passive run needs `--duration` [s]")
        if q0 is None:
            raise InputError(f"a passive run needs `--q0` ({', '.join(machine.joint_names)})")
        return None, None
    if args.spools:
        if args.controller:
            raise InputError("`--spools` is the controller (open loop); drop `--controller`")
        flags = _tuning_flags(args)
        if flags:
            raise InputError(f"{', '.join(flags)} tune a controller; a spool log has no gains")
        if args.cycle and args.duration is not None:
            raise InputError("`--duration` with `--spools` is for a run without a cycle")
        if not args.cycle and q0 is None:
            raise InputError(
                f"`--spools` without `--cycle` needs `--q0` ({', '.join(machine.joint_names)})"
            )
        return args.spools, args.cycle
    if not args.cycle:
        raise InputError(
            "state a cycle to follow (`--cycle paper-dig`) or ask for a passive run "
            "(`--passive --duration S --q0 ...`)"
        )
    if args.duration is not None:
        raise InputError("`--duration` is for passive runs; a cycle sets its own duration")
    default = "valve-servo" if args.actuation == "hydraulic" else "computed-torque"
    return args.controller or default, args.cycle


def cmd_simulate(args) -> int:

    machine = load_machine(args.machine)
    q0, qd0 = _initial_state(args, machine)
    _hydraulic_flags(args)
    controller, cycle = _controller(args, machine, q0)
    _sample_count(machine, args)
    gains = None if controller is None or args.spools else _gains(args, controller, machine)
    model = _heavier_bucket(machine, args.mass_error) if args.mass_error else None
    hydraulic = args.actuation == "hydraulic"
    extra = {"actuation": "hydraulic", "pressure0": args.pressure0} if hydraulic else {}
    result = simulate(
        machine,
        cycle,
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
        **extra,
    )
    label = f"spool log {Path(args.spools).name!r}" if args.spools else controller
    integrator = args.integrator or ("ros2" if hydraulic else "rk4")
    _print(args, result, machine, cycle, label, integrator)
    if result.success:
        return 0
    return 3 if np.all(result.outcomes.integration_ok) else 1


def _print(args, result, machine, cycle_name, controller, integrator) -> None:
    files = []
    if args.out:
        out = out_dir(args.out)
        with progress(simreport.figure_count(result), "report") as bar:
            files = [simreport.write_sim_csv(result, machine, out / "simulation.csv")]
            bar("csv")
            files += simreport.write_sim_figures(
                result, machine, out, progress=bar, cycle_name=cycle_name, controller=controller
            )
    if args.json:
        doc = simreport.sim_json(result, machine, cycle_name, controller)
        print(json.dumps(doc, allow_nan=False))
        return
    if controller is None:
        what = "passive"
    else:
        what = f"cycle '{cycle_name}' under {controller}" if cycle_name else str(controller)
    summary = simreport.sim_summary(result, machine, open_loop=bool(args.spools))
    verdict, rest = summary.split("\n", 1)
    print(verdict)  # what went wrong comes first
    act = ", hydraulic actuation" if result.actuation == "hydraulic" else ""
    print(f"{what}{act}, integrator {integrator}, dt {args.dt:g} s")
    print(rest)
    if files:
        print(f"\nReport written to {Path(args.out).resolve()}/:")
        for f in files:
            print(f"  {Path(f).name}")


def _sample_count(machine, args) -> None:
    """Refuse a run whose output would exceed MAX_SAMPLES, naming the flags to change."""
    if args.duration is not None:
        T, what, limit = args.duration, f"`--duration` {args.duration:g} s", MAX_NUMPY_STEPS
    elif not args.cycle:
        return  # a spool log's own length: simulate checks it
    else:
        T, what = cycle_duration_bound(machine, args.cycle), f"cycle {args.cycle!r}"
        limit = MAX_SAMPLES
    if T / args.dt > limit:
        raise InputError(
            f"{what} at `--dt` {args.dt:g} s asks for {T / args.dt:.3g} samples; the limit is "
            f"{limit:.3g}: raise `--dt`"
            + (" or shorten `--duration`" if args.duration is not None else " or shorten the cycle")
        )
