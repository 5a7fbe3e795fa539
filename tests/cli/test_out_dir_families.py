"""One output folder, one family of commands: run and filter share a folder (a run replaces
the earlier run's files), a sweep and a sizing each keep their own; every command refuses
a folder that holds another family's files, before solving (issue 21, item 9). The rule is
one table, socp.io.out_dir.families(); validate-dp writes no files."""

import re
import shutil

import pytest
from conftest import DATA

from socp.cli import main
from socp.io.out_dir import check_out_dir, families
from socp.model import InputError

SHORT = DATA / "short_line.toml"
SIZE = (f'routes = ["{SHORT}"]\nds = 20.0\n[size]\nbattery_scale = [0.8, 1.5]\n[cost]\nbattery_eur_per_kwh = 1500\n'
        "fuel_eur_per_l = 1.6\nservice_years = 5\ninterest_rate = 0.05\nannual_km = 70000\n")
SWEEP = f'routes = ["{SHORT}"]\nds = 20.0\n[grid]\negu_power_max_kw = [180]\n'
FAMILY = {"run": "run", "filter": "run", "sweep": "sweep", "size": "size"}


def _command(name: str, folder, out) -> list[str]:
    if name in ("sweep", "size"):
        f = folder / f"{name}.toml"
        f.write_text(SWEEP if name == "sweep" else SIZE)
        return [name, str(f), "--workers", "0", "--out", str(out)] + (["--quiet"] if name == "sweep" else [])
    first = str(SHORT) if name == "run" else "manhattan"
    return [name, first, "--ds", "20", "--out", str(out)]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The folder each command wrote, as it writes it (figures included)."""
    folders = {}
    for name in FAMILY:
        base = tmp_path_factory.mktemp(name)
        assert main(_command(name, base, base / "out")) == 0
        folders[name] = base / "out"
    return folders


@pytest.mark.parametrize("first", list(FAMILY))
@pytest.mark.parametrize("second", list(FAMILY))
def test_every_pair_of_commands(tmp_path, capsys, monkeypatch, written, first, second):
    if FAMILY[first] == FAMILY[second]:
        pytest.skip("one family: run then filter replaces the run (test_out_dir.py), a sweep resumes, a size redoes")
    import socp.apps.filtering
    import socp.apps.sizing
    import socp.apps.sweep
    import socp.apps.solve

    def solved(*args, **kwargs):
        raise AssertionError("solved before the output folder was checked")

    for module, name in ((socp.apps.solve, "solve"), (socp.apps.filtering, "filter_cycles"), (socp.apps.sweep, "sweep"),
                         (socp.apps.sizing, "size")):
        monkeypatch.setattr(module, name, solved)
    out = tmp_path / "out"
    shutil.copytree(written[first], out)
    before = sorted(p.name for p in out.iterdir())
    capsys.readouterr()
    assert main(_command(second, tmp_path, out)) == 1
    err = capsys.readouterr().err
    theirs, names = families()[FAMILY[first]]
    found = [n for n in names if n in before]
    assert err == f"socp: error: output folder '{out}' holds {theirs} ({', '.join(found)}); use another folder\n"
    assert sorted(p.name for p in out.iterdir()) == before


def test_the_table_covers_every_file_name(tmp_path):
    """Any one file of another family is enough; a family's own files never are."""
    table = families()
    assert set(table) == {"run", "sweep", "size"}
    names = [n for _, files in table.values() for n in files]
    assert len(names) == len(set(names))  # no file is two families'
    for writes in table:
        for family, (theirs, files) in table.items():
            for name in files:
                folder = tmp_path / f"{writes}-{name}"
                folder.mkdir()
                (folder / name).write_text("")
                if family == writes:
                    assert check_out_dir(folder, writes) == folder
                else:
                    with pytest.raises(InputError, match=re.escape(f"holds {theirs} ({name}); use another folder")):
                        check_out_dir(folder, writes)


def test_the_written_files_are_in_the_table(written):
    """What each command really writes is what the table says it writes."""
    for command, folder in written.items():
        _, files = families()[FAMILY[command]]
        assert {p.name for p in folder.iterdir()} <= set(files), command
