"""Re-assembly for another vehicle on the same grid (``build_scp_problem(like=...)``): the
previous problem's CSC order and re-linearised positions are reused where the pattern is
the same, and the problem is exactly the one a fresh assembly gives, pattern or not."""

import numpy as np
import pytest

from socp import Vehicle, vehicle as make_vehicle
from socp.assemble import build_scp_problem
from socp.assemble.csc import Triplets
from socp.core.reference import initial_reference


def _same_problem(a, b) -> None:
    for m in ("A", "P"):
        x, y = getattr(a, m), getattr(b, m)
        assert x.shape == y.shape
        assert np.array_equal(x.indptr, y.indptr) and np.array_equal(x.indices, y.indices)
        assert np.array_equal(x.data, y.data)
    assert np.array_equal(a.b, b.b) and np.array_equal(a.q, b.q) and a.constant_kj == b.constant_kj
    assert np.array_equal(a.entry_position, b.entry_position)
    for got, want in zip(a.update.changed_entries(), b.update.changed_entries()):
        assert np.array_equal(got, want)


@pytest.mark.parametrize("other", [
    dict(battery_scale=0.6), dict(battery_scale=3.0, generator_scale=0.7), dict(mass_kg=18_000.0),
])
def test_a_resized_vehicle_like_the_last_equals_a_fresh_assembly(short_grid, other):
    base = Vehicle()
    v = initial_reference(short_grid, base)
    before = build_scp_problem(short_grid, base, v)
    before.update.changed_entries()  # asked once, as a solver does
    bus = base.replace(**other)
    reused = build_scp_problem(short_grid, bus, v, like=before)
    _same_problem(reused, build_scp_problem(short_grid, bus, v))
    assert reused.update._changed is before.update._changed  # taken over, not recomputed
    assert not np.shares_memory(reused.A.indices, before.A.indices)  # each problem owns its pattern


def test_another_pattern_like_the_last_is_assembled_afresh(short_grid):
    """Another powertrain (other columns and rows): the old order is refused, the problem
    is the fresh one and its positions its own."""
    hybrid = Vehicle()
    electric = make_vehicle(powertrain="battery-electric", battery_energy_min_kwh=2, battery_energy_max_kwh=12)
    v = initial_reference(short_grid, hybrid)
    before = build_scp_problem(short_grid, hybrid, v)
    before.update.changed_entries()
    other = build_scp_problem(short_grid, electric, v, like=before)
    _same_problem(other, build_scp_problem(short_grid, electric, v))
    assert other.update._changed is not before.update._changed


def test_triplets_refuse_an_order_whose_entries_moved():
    """Same sizes and entry count, one entry in another row: sorted afresh."""
    def build(rows, like=None):
        t = Triplets(3)
        t.rows(np.zeros(3))
        t.add(np.asarray(rows), np.array([0, 1, 2]), np.array([1.0, 2.0, 3.0]))
        return t.build(like)

    A, _, pos = build([0, 1, 2])
    B, _, pos_b = build([2, 1, 0], like=(A, pos))
    assert B.toarray().tolist() == [[0, 0, 3], [0, 2, 0], [1, 0, 0]]
    C, _, _ = build([0, 1, 2], like=(B, pos_b))
    assert np.array_equal(C.toarray(), A.toarray())
