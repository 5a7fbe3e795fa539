"""The command line: thin over the API, one-line errors, files written."""

import json

import pytest
from conftest import DATA

from socp.cli import main


def test_run_route_json(tmp_path, capsys):
    code = main(["run", str(DATA / "short_line.toml"), "--json", "--out", str(tmp_path), "--no-plot"])
    out = capsys.readouterr().out
    summary = json.loads(out)
    assert code == 0
    for key in ("converged", "iterations", "verified", "max_violation", "fuel_mj", "fuel_l_per_100km", "distance_m",
                "driving_time_s", "interval_times_s", "braking_energy_kwh", "drag_energy_kwh", "max_speed_kmh",
                "mean_speed_kmh", "solve_time_s"):
        assert key in summary, key
    assert summary["converged"] and summary["verified"]
    assert summary["distance_m"] == pytest.approx(1400.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cycle.csv", "profile.csv", "summary.json"]
    header = (tmp_path / "cycle.csv").read_text().splitlines()[0]
    assert header == "time_s,speed_kmh,distance_m,grade_percent"


def test_run_writes_plot_and_table(tmp_path, capsys):
    code = main(["run", str(DATA / "short_line.toml"), "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    assert "reference" in out and "optimum" in out and "Braking energy (kWh)" in out and "exact re-check: clean" in out
    assert (tmp_path / "profile.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "content, message",
    [
        ("name = 'x'\n[[stops]]\nposition_m = 0.0\n", "at least two"),
        ("name = 'x\n", "not valid TOML"),
        ("nme = 'x'\n", "did you mean 'name'"),
    ],
)
def test_bad_route_file_is_one_line_error(tmp_path, capsys, content, message):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    code = main(["run", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_infeasible_budget_is_one_line_error(tmp_path, capsys):
    text = (DATA / "short_line.toml").read_text().replace("max_time_s = 95.0", "max_time_s = 20.0")
    f = tmp_path / "tight.toml"
    f.write_text(text)
    code = main(["run", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1 and "interval 2 (640 m -> 1400 m)" in err and "minimum achievable time" in err
    assert len(err.strip().splitlines()) == 1


def test_vehicle_file_is_used(tmp_path, capsys):
    veh = tmp_path / "bus.toml"
    veh.write_text("mass_kg = 12000\n")
    main(["run", str(DATA / "short_line.toml"), "--json", "--no-plot", "--out", str(tmp_path), "--vehicle", str(veh)])
    light = json.loads(capsys.readouterr().out)["fuel_mj"]
    main(["run", str(DATA / "short_line.toml"), "--json", "--no-plot", "--out", str(tmp_path)])
    heavy = json.loads(capsys.readouterr().out)["fuel_mj"]
    assert light < heavy


def test_import_and_help_compile_nothing(tmp_path):
    """`import socp` and `socp --help` must not JIT-compile (numba compiles lazily, cached)."""
    import subprocess
    import sys

    code = (
        "import sys, numba\n"
        "from socp.cli import main\n"
        "import socp, socp.assemble.kernels as k\n"
        "try:\n    main(['run', '--help'])\nexcept SystemExit:\n    pass\n"
        "from numba.core.registry import CPUDispatcher\n"
        "import gc\n"
        "compiled = [d.py_func.__name__ for d in gc.get_objects() if isinstance(d, CPUDispatcher) and d.signatures]\n"
        "print('COMPILED', compiled)\n"
    )
    # in a folder of its own: the checkout's socp/ is not the installed package
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert "COMPILED []" in out.stdout, out.stdout


def test_version(capsys):
    import socp

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"socp {socp.__version__}\n"


def test_python_m_socp(tmp_path):
    import subprocess
    import sys

    import socp

    out = subprocess.run([sys.executable, "-m", "socp", "--version"], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout == f"socp {socp.__version__}\n", out.stderr
