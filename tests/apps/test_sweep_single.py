"""A sweep of a single case runs in the sweep's own process, whatever ``workers`` says: a
pool would give it no parallel work and cost its start (the forkserver's preload, a worker,
a cold solver there: about 0.5 s of CPU, bench/bench_sweep_peer.py). Two cases still go to
the pool."""

import pytest
from conftest import DATA

import socp.apps.sweep as sweep_module
from socp.apps.sweep import sweep
from socp.apps.sweep.worker import clear_cache

SHORT = DATA / "short_line.toml"


def _no_pool(monkeypatch):
    def refuse(*_, **__):
        raise AssertionError("a pool was started for a single case")

    monkeypatch.setattr(sweep_module, "run_processes", refuse)
    monkeypatch.setattr(sweep_module, "start_forkserver", refuse)


def test_one_case_runs_here_with_the_same_row(monkeypatch, tmp_path):
    clear_cache()  # each sweep below from a cold solver (no warm start from the one before)
    here = sweep({"egu_power_max_kw": [180.0]}, [str(SHORT)], ds=20.0, workers=0, frame=False)
    _no_pool(monkeypatch)
    for workers in (2, None):
        clear_cache()
        row, = sweep({"egu_power_max_kw": [180.0]}, [str(SHORT)], ds=20.0, workers=workers, frame=False,
                     out=tmp_path / f"w{workers}")
        assert row["status"] == here[0]["status"] == "optimal" and row["verified"]
        assert row["fuel_mj"] == pytest.approx(here[0]["fuel_mj"], rel=1e-9)


def test_two_cases_go_to_the_pool(monkeypatch):
    seen = []

    def pool(tasks, record, runner, workers):
        seen.append((len(tasks), workers))
        for t in tasks:
            record(sweep_module.cases.failed_row(t, "not run: the test's pool"))

    monkeypatch.setattr(sweep_module, "run_processes", pool)
    monkeypatch.setattr(sweep_module, "start_forkserver", lambda: None)
    rows = sweep({"egu_power_max_kw": [180.0, 170.0]}, [str(SHORT)], ds=20.0, workers=2, frame=False)
    assert seen == [(2, 2)] and len(rows) == 2
