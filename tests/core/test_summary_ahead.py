"""``solve(..., summary_ahead=True)`` (``socp run``): the reference column's exact drive on a
thread beside the SCP, the sensitivities beside the optimum's re-drive (``core/ahead.py``),
and ``Result.summary()`` the same figures to the last bit as without it."""

import numpy as np
import pytest

import socp
import socp.core.continuation as cont
from socp.core.ahead import ReferenceAhead

from conftest import without_timings as _figures


@pytest.mark.parametrize("continuation", [False, True])
def test_the_summary_ahead_is_the_summary(short_route, monkeypatch, continuation):
    if continuation:  # the short line at 2 m has 701 nodes
        monkeypatch.setattr(cont, "CONTINUATION_MIN_NODES", 200)
    ds = 2.0 if continuation else 10.0
    ahead = socp.solve(short_route, ds=ds, summary_ahead=True)
    plain = socp.solve(short_route, ds=ds)
    assert ahead.ok and plain.ok and (ahead.coarse is not None) == continuation
    assert isinstance(ahead._reference_ahead, ReferenceAhead) and plain._reference_ahead is None
    assert ahead._ahead is not None and ahead._ahead[0] is None and ahead._ahead[1] is not None  # all of them
    assert plain._ahead is None
    got, want = ahead.summary(), plain.summary()
    assert got["sensitivities"] and got["reference"]["fuel_mj"] > got["fuel_mj"]
    assert _figures(got) == _figures(want)
    assert ahead.sensitivities is ahead._ahead[1]


def test_a_failed_reference_drive_is_raised_where_the_reference_is_asked_for(short_grid, vehicle):
    v = np.zeros(short_grid.n_nodes + 5)  # no speed per node: evaluate_profile refuses it
    with pytest.raises(Exception) as raised:
        ReferenceAhead(short_grid, vehicle, v).result()
    with pytest.raises(type(raised.value)):
        socp.core.evaluate.evaluate_profile(short_grid, vehicle, v)


def test_the_summary_without_ahead_drives_the_reference_beside_the_sensitivities(short_route):
    r = socp.solve(short_route, ds=10.0)
    assert r._reference is None and r._sensitivities is None
    s = r.summary()
    assert r._reference is not None and r._sensitivities is not None and s["sensitivities"] and s["reference"]
