"""The installed package: one import name, its data, and user folders that shadow nothing."""

import json
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

import socp

CHECKOUT = Path(__file__).resolve().parents[2]
SHORT_LINE = Path(__file__).resolve().parents[1] / "data" / "short_line.toml"


def _editable() -> bool:
    text = metadata.distribution("socp-cycles").read_text("direct_url.json")
    return bool(text and json.loads(text).get("dir_info", {}).get("editable"))


def test_version_and_package_data():
    assert socp.__version__ == metadata.version("socp-cycles")
    from socp.model import bundled_cycles, bundled_lines, line_path

    assert {"braunschweig", "manhattan"} <= set(bundled_cycles())
    assert {"example_line", "dp_line"} <= set(bundled_lines())
    assert line_path("dp_line").is_file()
    assert (Path(socp.model.__file__).parent / "cycles" / "PROVENANCE.md").is_file()
    if not _editable():  # the tests run against the installed package, not the checkout's folders
        assert Path(socp.__file__).resolve().parent != CHECKOUT / "socp"
        assert Path(socp.model.__file__).resolve().parent != CHECKOUT / "model"


@pytest.mark.parametrize("shadow", ["modules", "package"])
def test_user_folder_with_model_and_assemble_of_its_own(tmp_path, shadow):
    """A script beside a model.py and an assemble.py (or a model/ package) of the user's
    imports socp and solves: socp's own layers are socp.model and socp.assemble."""
    if shadow == "modules":
        (tmp_path / "model.py").write_text("raise ImportError('the user model.py was imported')\n")
        (tmp_path / "assemble.py").write_text("raise ImportError('the user assemble.py was imported')\n")
    else:
        (tmp_path / "model").mkdir()
        (tmp_path / "model" / "__init__.py").write_text("InputError = None  # the user's own\n")
    script = tmp_path / "study.py"
    script.write_text(
        "import socp\n"
        f"r = socp.solve(socp.load_route({str(SHORT_LINE)!r}), ds=50.0)\n"
        "print('OK' if r.ok else r.status)\n")
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "OK"


def test_wheel_installs_only_socp(tmp_path):
    """The wheel's top-level names: the socp package, its dist-info, nothing else (no
    model/, assemble/, output folders)."""
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(CHECKOUT)],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    wheel, = tmp_path.glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"socp"}
    assert "socp/model/lines/example_line.toml" in names and "socp/assemble/layout.py" in names
    assert "socp/model/cycles/braunschweig.csv" in names
