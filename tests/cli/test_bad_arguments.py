"""Bad arguments at the command line: one ``socp: error:`` line naming the option or the
file and what was expected, before anything is solved (issue 21, item 2)."""

import sys
from pathlib import Path

import pytest
from conftest import DATA

from socp.cli import main

SHORT = DATA / "short_line.toml"


@pytest.fixture
def no_solving(monkeypatch):
    """Every solver entry the commands use fails the test if it is reached."""
    import socp.apps.dp
    import socp.apps.filtering
    import socp.apps.sizing
    import socp.apps.sweep
    import socp.apps.solve

    def solved(*args, **kwargs):
        raise AssertionError("solved before the arguments were checked")

    for module, name in ((socp.apps.solve, "solve"), (socp.apps.filtering, "filter_cycles"), (socp.apps.sweep, "sweep"),
                         (socp.apps.sizing, "size"), (socp.apps.dp, "compare")):
        monkeypatch.setattr(module, name, solved)


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("socp: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err.rstrip("\n").removeprefix("socp: error: ")


@pytest.mark.parametrize("command", [["run", str(SHORT)], ["filter", "manhattan"]])
@pytest.mark.parametrize("option, value, message", [
    ("--eps", "0", "--eps must be a number > 0 (m/s), got 0"),
    ("--eps", "-1", "--eps must be a number > 0 (m/s), got -1"),
    ("--eps", "nan", "--eps must be a number > 0 (m/s), got nan"),
    ("--eps", "inf", "--eps must be a number > 0 (m/s), got inf"),
    ("--max-iter", "0", "--max-iter must be an integer >= 1 (SCP iterations), got 0"),
    ("--max-iter", "-3", "--max-iter must be an integer >= 1 (SCP iterations), got -3"),
    ("--ds", "nan", "--ds must be a number > 0 (m), got nan"),
])
def test_solver_numbers_are_checked_first(tmp_path, capsys, no_solving, command, option, value, message):
    out = tmp_path / "out"
    assert main([*command, option, value, "--out", str(out)]) == 1
    assert _one_line(capsys) == message
    assert not out.exists()


@pytest.mark.parametrize("command, what", [
    (["run", "{d}"], "route"),
    (["run", str(SHORT), "--vehicle", "{d}"], "vehicle"),
    (["run", str(SHORT), "--vehicle", "{d}.json"], "vehicle"),
    (["filter", "manhattan", "--vehicle", "{d}"], "vehicle"),
    (["filter", "{d}"], "cycle"),
    (["filter", "manhattan", "--stops", "{d}"], "stops"),
    (["filter", "manhattan", "--signals", "{d}"], "signals"),
    (["sweep", "{d}", "--out", "{o}"], "sweep"),
    (["size", "{d}"], "sizing"),
    (["validate-dp", "{d}"], "route"),
    (["validate-dp", "--vehicle", "{d}"], "vehicle"),
])
def test_a_folder_where_a_file_is_expected(tmp_path, capsys, no_solving, command, what):
    folder = tmp_path / "inputs"
    for d in (folder, Path(f"{folder}.json")):
        d.mkdir()
    argv = [a.format(d=folder, o=tmp_path / "o") for a in command]
    if argv[0] in ("run", "filter", "size"):
        argv += ["--out", str(tmp_path / "o")]
    assert main(argv) == 1
    named = next(a for a in argv if a.startswith(str(folder)))
    assert _one_line(capsys) == f"{named}: is a folder, not a {what} file"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc refuses new folders on Linux")
@pytest.mark.parametrize("command", [["run", str(SHORT)], ["filter", "manhattan"], ["size", "examples/size.toml"],
                                     ["sweep", "examples/sweep.toml"]])
def test_an_out_folder_the_system_refuses_is_found_before_solving(capsys, no_solving, command):
    """``os.access`` says yes to root for /proc; only trying to make the folder tells."""
    if command[0] in ("size", "sweep"):
        command = [command[0], str(Path(__file__).parents[2] / command[1])]
    assert main([*command, "--out", "/proc/socp-out"]) == 1
    assert _one_line(capsys) == ("output folder '/proc/socp-out' cannot be created: the system refuses a folder in "
                                 "'/proc' (No such file or directory)")


def test_a_file_refused_while_writing_is_one_line(tmp_path, capsys, monkeypatch):
    """A disk that fills after the up-front check: the system's words, the file, no traceback."""
    import socp.io.outputs

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "o" / "profile.csv"))

    monkeypatch.setattr(socp.io.outputs, "write_outputs", full)
    assert main(["run", str(SHORT), "--ds", "20", "--no-plot", "--out", str(tmp_path / "o")]) == 1
    assert _one_line(capsys) == f"{tmp_path / 'o' / 'profile.csv'}: No space left on device"


@pytest.mark.parametrize("command", [["size", "examples/size.toml"], ["sweep", "examples/sweep.toml"]])
def test_workers_below_zero(tmp_path, capsys, no_solving, command):
    toml = str(Path(__file__).parents[2] / command[1])
    assert main([command[0], toml, "--workers", "-1", "--out", str(tmp_path / "o")]) == 1
    assert "workers must be an integer >= 0" in _one_line(capsys)
