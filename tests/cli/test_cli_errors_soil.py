"""The soil flags shared by `cycle`, `simulate` and `report` (cli/common.add_soil_arguments)."""

import pytest

from backhoe.cli.main import main

_BASE = {
    "cycle": ["cycle", "--machine", "mini-backhoe", "--cycle", "work-cycle"],
    "simulate": ["simulate", "--machine", "mini-backhoe", "--cycle", "work-cycle"],
    "report": ["report", "--machine", "mini-backhoe", "--cycle", "work-cycle", "--out", "x"],
}


@pytest.mark.parametrize("command", sorted(_BASE))
@pytest.mark.parametrize(
    "extra, message",
    [
        (["--terrain", "flat:0"], "`--terrain` goes with `--soil`"),
        (["--soil-model", "balovnev"], "`--soil-model` goes with `--soil`"),
    ],
)
def test_soil_flags_go_together(command, extra, message, capsys, tmp_path):
    argv = [tmp_path.as_posix() if a == "x" else a for a in _BASE[command]] + extra
    assert main(argv=argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_simulate_soil_needs_terrain(capsys):
    assert main(argv=_BASE["simulate"] + ["--soil", "loam"]) == 2
    assert "`--soil` needs `--terrain`" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["cycle", "report"])
def test_dt_must_be_positive(command, capsys, tmp_path):
    argv = [tmp_path.as_posix() if a == "x" else a for a in _BASE[command]] + ["--dt", "-1"]
    assert main(argv=argv) == 2
    assert "`--dt` must be a positive number of seconds; got -1.0" in capsys.readouterr().err
