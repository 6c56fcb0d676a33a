"""Fuzzing the command line through backhoe.cli.main.main([...]).

Every run exits 0 (or 1 for `ik` without a solution) with valid JSON, or 2 with one line on
stderr; no traceback, no numpy warning, no NaN or Infinity in the JSON."""

import subprocess
import sys
import warnings

from fuzz.fuzzkit import MAX_MESSAGE, no_nan_json
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from backhoe.cli.main import main

FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# a valid command line of each command, whose tokens the fuzzer replaces, drops or extends
BASE = {
    "torques": "torques --machine mini-backhoe --q 0.2 5.1 6.2 --qd 0.3 0.2 0.3 --qdd 0 0 0 "
    "--force 7626 --digging-angle 75.82 --split-angle 5.73 --json",
    "kinematics": "kinematics --machine mini-backhoe --q 0.2618 5.1569 6.2832 --json",
    "ik": "ik --machine mini-backhoe --tip 2.125 -0.618 --bucket-angle -49.53 --json",
    "cylinders": "cylinders --machine mini-backhoe --q 15 295 360 --deg --json",
    "soil": "soil --model mckyes --soil loam --depth 0.2 --width 0.6 --rake 70 --json",
    "balovnev": "soil --model balovnev --soil loam --machine mini-backhoe --depth 0.2 --width 0.45 "
    "--rake 70 --json",
    "zelenin": "soil --model zelenin --soil clay-loam --blow-count 8 --depth 0.2 --width 0.6 "
    "--rake 70 --json",
    "constant": "soil --model constant --force 7626 --split-angle 5.73 --depth 0.2 --width 0.6 "
    "--rake 70 --json",
}
# latex derives M, H, G symbolically (tens of seconds the first time): only its bad input here
LATEX_BAD = ["nope", "/dev/zero", "/tmp", "a" * 5000, "", "nul\0byte"]
TOKENS = st.one_of(
    st.sampled_from(
        [
            "nan",
            "inf",
            "-inf",
            "1e309",
            "-1e308",
            "1e300",
            "1e12",
            "1e13",
            "-0",
            "5e-324",
            "0",
            "90",
            "89.9999",
            "360",
            "720",
            "-1",
            "1e-300",
            "abc",
            "",
            "\n",
            "0x10",
            "1_0",
            "٣",
            "mini-backhoe-swing",
            "/dev/zero",
            "/dev/urandom",
            "/tmp",
            "a" * 5000,
            "nope.toml",
            "--deg",
            "--json",
            "--no-load",
            "--state",
            "paper-breakout",
            "--q",
            "--blow-count",
            "--surcharge",
            "1e30",
            "elbow-down",
            "gravel",
            "dry-sand",
            "paper",
            "lagrange-euler",
        ]
    ),  # fmt: skip
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**20), 10**20).map(str),
)


@st.composite
def argvs(draw):
    argv = BASE[draw(st.sampled_from(sorted(BASE)))].split()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(1, len(argv)))
        kind = draw(st.sampled_from(["replace", "replace", "drop", "insert"]))
        if kind == "replace" and i < len(argv):
            argv[i] = draw(TOKENS)
        elif kind == "drop" and i < len(argv):
            del argv[i]
        else:
            argv.insert(i, draw(TOKENS))
    return argv


NUMBERS = st.one_of(
    st.sampled_from(
        [
            "1e300",
            "-1e300",
            "1e200",
            "1e13",
            "1e-300",
            "0",
            "-0.2",
            "89.9999",
            "720",
            "295",
            "nan",
            "inf",
            "20",
            "-20",
        ]
    ),  # fmt: skip
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


@st.composite
def numeric_argvs(draw):
    """A valid command line with some of its numbers replaced by extreme or odd ones."""
    argv = BASE[draw(st.sampled_from(sorted(BASE)))].split()
    slots = [i for i, tok in enumerate(argv) if _is_number(tok)]
    for i in draw(st.lists(st.sampled_from(slots), min_size=1, max_size=3, unique=True)):
        argv[i] = draw(NUMBERS)
    return argv


def run(capsys, argv):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = main(argv=argv)
        except SystemExit as stop:  # argparse's own errors and --help
            code = stop.code
    out = capsys.readouterr()
    return code, out.out, out.err, caught


def check_run(argv, code, out, err, caught):
    assert not caught, f"{argv}: warning {caught[0].message}"
    assert "Traceback" not in err
    if argv[0] == "ik" and code == 1:  # no solution: a valid answer, with success false
        if "--json" in argv:
            assert no_nan_json(out)["success"] is False
        return
    assert code in (0, 2), f"{argv}: exit {code}; stderr {err[:300]}"
    if code == 2:
        assert err.startswith("backhoe: error: ") and err.count("\n") == 1, f"{argv}: {err!r}"
        assert len(err) <= MAX_MESSAGE + 20, f"{argv}: {len(err)} characters"
        return
    assert err == "", f"{argv}: {err[:300]}"
    if "--json" in argv and "-h" not in argv and "--help" not in argv:
        no_nan_json(out)
    else:
        assert "nan" not in out.lower().split() and "inf" not in out.lower().split()


@FUZZ
@given(argv=argvs())
def test_cli_flags(capsys, argv):
    check_run(argv, *run(capsys, argv))


@FUZZ
@given(argv=numeric_argvs())
def test_cli_numbers(capsys, argv):
    check_run(argv, *run(capsys, argv))


def test_the_valid_command_lines_succeed(capsys):
    # the fuzzer's starting points are valid: what it breaks, it breaks from a working call
    for name, line in BASE.items():
        argv = line.split()
        code, out, err, caught = run(capsys, argv)
        assert code == 0, f"{name}: {err}"
        check_run(argv, code, out, err, caught)


def test_latex_bad_machines(capsys):
    for machine in LATEX_BAD:
        argv = ["latex", "--machine", machine]
        code, out, err, caught = run(capsys, argv)
        assert code == 2 and out == ""
        check_run(argv, code, out, err, caught)


def test_broken_pipe_exits_quietly():
    # `backhoe ... | head`: the reader has gone before the output is written (closed at once,
    # while the child is still importing)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "backhoe",
            "torques",
            "--machine",
            "mini-backhoe",
            "--state",
            "paper-breakout",
        ],  # fmt: skip
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.stderr.close()
    code = proc.wait(timeout=120)
    assert err == "" and code == 141  # 128 + SIGPIPE, as a Unix tool killed by the signal
