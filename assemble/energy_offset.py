"""Battery energy in solver units that do not grow with the pack (docs/method.md, *Scaling*).

The battery energy columns ``E`` are kJ: a 1000 kWh pack puts 3.6e6 into ``x`` and its
window rows hold slacks of that size, where everything else is O(1)-O(1e3). With
equilibration off (``core/conic.py: FAST_SETTINGS``) Clarabel judges feasibility and
stationarity relative to ``max(1, |b| + |x| + |s|)`` and ``|q| + |x| + |z|``, so a big pack
loosens the accuracy of every row (measured on the built-in line, one solve at 3000 kWh:
speeds 1e-3 m/s off at Clarabel's 1e-8; the SCP's deltas then wander at 1e-3 and take 11
iterations instead of 4), and the window rows' huge non-binding slacks cost interior-point
iterations (36-61 a solve at 3000 kWh, 33-36 at 300 kWh).

Two changes of units, neither a change of the problem:

Packs up to ``SMALL_PACK_KJ`` keep absolute kJ (see there).

- **offset**: the columns hold ``E - E_ref`` (``E_ref`` the start charge where it is fixed,
  else the middle of the window). Every row where ``E`` enters as a difference (battery
  dynamics, the eliminated battery force ``(E_k - E_next) / ds`` in the tangent limits and
  loss cones, the cyclic closure) has zero row sum on the ``E`` columns and is unchanged;
  only rows with constant coefficients on ``E`` (window, after-dwell floor, end floor,
  start charge) move their right-hand side, ``b -= E_ref * rowsum``, and the objective's
  constant takes ``E_ref * sum(q_E)``. None of those rows is re-linearised, so the in-place
  updates are untouched. Solution readers (``layout.py``) add ``E_ref`` back.
- **row scale**: the nonnegative rows with constant coefficients on ``E`` (the window rows)
  are multiplied by ``1 / max(1, half window / WINDOW_UNIT_KJ)``, so that their slacks span
  O(1e3) whatever the pack. Both sides of the window must be scaled alike (measured: the
  lower side alone 55-58 iterations, the upper alone 48-92, both 23-26). Their duals are
  scaled by the inverse: :func:`move_point` carries a primal-dual point between two
  problems of one pattern (``core/sensitivity.py`` re-assembles at moved sizes).
"""

from __future__ import annotations

import numpy as np

from ..model import Vehicle
from ..model.errors import InternalError, PatternError
from ..model.units import KJ

# half the battery window spans this many units in the scaled window rows
WINDOW_UNIT_KJ = 1000.0
# A pack whose window ends at or below this is already in the O(1e3) range of the other
# rows and keeps absolute kJ, bit for bit as before: the paper's 1.2 kWh hybrid (4320 kJ),
# whose figures are pinned (tests/golden.py). Its braking energy is nearly degenerate (the
# split between friction brakes and regeneration into a full battery): any change of the
# exact re-drive's units moves it by 7e-4 relative (measured), at the same fuel to 1e-9.
SMALL_PACK_KJ = 1e4


def reference_energy_kj(vehicle: Vehicle) -> float:
    """``E_ref``: the start charge where it is given, else the middle of the window (kJ)."""
    if not vehicle.charge_sustaining:
        return vehicle.battery_start_j / KJ
    return 0.5 * (vehicle.battery_energy_max_j + vehicle.battery_energy_min_j) / KJ


def window_row_scale(vehicle: Vehicle) -> float:
    half_kj = 0.5 * (vehicle.battery_energy_max_j - vehicle.battery_energy_min_j) / KJ
    return 1.0 / max(1.0, half_kj / WINDOW_UNIT_KJ)


def offset_battery_energy(problem, vehicle: Vehicle) -> None:
    """Rewrite ``problem`` (just assembled, absolute kJ in ``E``) in place: offset ``E`` by
    ``E_ref`` and scale the window rows (module docstring). Records ``e_offset_kj``,
    ``window_rows`` and ``window_scale`` on the layout."""
    lay = problem.layout
    if vehicle.battery_energy_max_j / KJ <= SMALL_PACK_KJ:
        lay.e_offset_kj, lay.window_rows, lay.window_scale = 0.0, np.zeros(0, dtype=np.int64), 1.0
        return
    A = problem.A
    e_cols = np.zeros(A.shape[1], dtype=bool)
    e_cols[lay.E] = True
    col_of_entry = np.repeat(np.arange(A.shape[1]), np.diff(A.indptr))
    on_e = e_cols[col_of_entry]
    rowsum = np.bincount(A.indices[on_e], weights=A.data[on_e], minlength=A.shape[0])
    constant_rows = np.flatnonzero(rowsum != 0.0)
    spec = problem.update
    if spec is not None:  # a row whose right-hand side is re-linearised must see E as a difference
        if (rowsum[spec.rewritten()[1]] != 0.0).any():  # masks: this runs at every assembly
            raise InternalError("a re-linearised row has constant coefficients on the battery energy")
    e_ref = reference_energy_kj(vehicle)
    problem.b[constant_rows] -= e_ref * rowsum[constant_rows]
    problem.constant_kj += e_ref * float(problem.q[lay.E].sum())
    # the window rows: constant coefficients on E, in the nonnegative cone
    nz, nn = problem.n_zero, problem.n_nonneg
    window = constant_rows[(constant_rows >= nz) & (constant_rows < nz + nn)]
    scale = window_row_scale(vehicle)
    if scale != 1.0 and window.size:
        in_window = np.zeros(A.shape[0], dtype=bool)
        in_window[window] = True
        entries = in_window[A.indices]
        if spec is not None:
            if entries[spec.rewritten()[0]].any():
                raise InternalError("a re-linearised entry lies in a battery window row")
        A.data[entries] *= scale
        problem.b[window] *= scale
    lay.e_offset_kj, lay.window_rows, lay.window_scale = e_ref, window, scale


def move_point(x: np.ndarray, z: np.ndarray, source, target, s: np.ndarray | None = None) -> tuple:
    """A primal-dual point of problem ``source`` in the units of ``target`` (the same
    pattern, e.g. re-assembled for a moved battery size): the same battery energies and the
    same unscaled multipliers; with ``s``, also the slacks (``(x, z, s)``)."""
    a, b = source.layout, target.layout
    x = np.array(x, dtype=float)
    x[a.E] += a.e_offset_kj - b.e_offset_kj
    z = np.array(z, dtype=float)
    if not np.array_equal(a.window_rows, b.window_rows):
        raise PatternError("the two problems' battery window rows differ")
    z[a.window_rows] *= a.window_scale / b.window_scale
    if s is None:
        return x, z
    s = np.array(s, dtype=float)
    s[a.window_rows] *= b.window_scale / a.window_scale
    return x, z, s
