"""Output folders: checked before any solving, never holding the files of two runs, and
nothing that is not socp's touched."""

import json

import pytest
from conftest import DATA

from socp.cli import main
from socp_process import socp

SHORT = DATA / "short_line.toml"


@pytest.mark.parametrize("command", [["run", SHORT], ["filter", "manhattan"]])
def test_out_that_cannot_be_a_folder_is_one_line_before_solving(tmp_path, command):
    taken = tmp_path / "taken"
    taken.write_text("mine\n")
    r = socp(*command, "--out", taken, cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr == f"socp: error: output folder '{taken}' is an existing file; give a folder\n"
    r = socp(*command, "--out", taken / "sub", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr == f"socp: error: output folder '{taken / 'sub'}' cannot be created: '{taken}' is a file\n"
    assert taken.read_text() == "mine\n"


def test_out_is_checked_before_the_solve(tmp_path, monkeypatch, capsys):
    import socp.apps.solve

    def no_solve(*args, **kwargs):
        raise AssertionError("solved before the output folder was checked")

    monkeypatch.setattr(socp.apps.solve, "solve", no_solve)
    (tmp_path / "taken").write_text("")
    assert main(["run", str(SHORT), "--out", str(tmp_path / "taken")]) == 1
    assert "is an existing file" in capsys.readouterr().err


def test_a_folder_holds_one_run(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    assert socp("filter", "manhattan", "--out", out, cwd=tmp_path).returncode == 0
    assert {p.name for p in out.iterdir()} == {"notes.txt", "profile.csv", "cycle.csv", "summary.json",
                                              "profile.png", "filter.png"}
    r = socp("run", SHORT, "--no-plot", "--out", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "(removed profile.png, filter.png of an earlier run)" in r.stdout
    assert {p.name for p in out.iterdir()} == {"notes.txt", "profile.csv", "cycle.csv", "summary.json"}
    assert json.loads((out / "summary.json").read_text())["route"] == "Short test line"
    assert (out / "notes.txt").read_text() == "mine\n"


def test_run_and_sweep_keep_to_their_own_folders(tmp_path):
    sweep_dir = tmp_path / "sweep-out"
    sweep_dir.mkdir()
    (sweep_dir / "results.csv").write_text("case_id,route\n")
    r = socp("run", SHORT, "--out", sweep_dir, cwd=tmp_path)
    assert r.returncode == 1 and "holds a sweep's results (results.csv); use another folder" in r.stderr
    run_dir = tmp_path / "run-out"
    run_dir.mkdir()
    (run_dir / "summary.json").write_text("{}\n")
    toml = tmp_path / "sweep.toml"
    toml.write_text(f'routes = ["{SHORT}"]\nds = 20.0\n[grid]\negu_power_max_kw = [180]\n')
    r = socp("sweep", toml, "--out", run_dir, cwd=tmp_path)
    assert r.returncode == 1 and "holds the files of a socp run (summary.json)" in r.stderr
    assert {p.name for p in run_dir.iterdir()} == {"summary.json"}


def test_files_of_socps_names_are_left_alone_without_a_run_of_socp(tmp_path):
    """A folder of the user's with a profile.png of their own: it is not taken for socp's."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "profile.png").write_bytes(b"my own figure")
    r = socp("run", SHORT, "--no-plot", "--out", out, cwd=tmp_path)
    assert r.returncode == 0 and "removed" not in r.stdout
    assert (out / "profile.png").read_bytes() == b"my own figure"
