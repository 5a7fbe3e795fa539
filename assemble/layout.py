"""Where each variable and row family of an assembled problem lives.

Only ``assemble`` knows the column order and the row positions: the solver loop, row
screening, the evaluation and the verification ask a layout for the speeds, forces and
battery energy of a solution, for a point built from them, and for the rows of a family.
Index arrays point into ``x`` (columns) or into ``A``'s rows; values are in the scaled
units of ``problem.py`` inside ``x`` and in SI where a method returns them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..model.units import KJ, KN
from ..model.errors import InputError


@dataclass(eq=False)
class _PowerSplitColumns:
    """Per segment: EM wheel force F_M (mean over the segment), its electric demand y, then
    the column groups of the powertrain's sources (``own``, by name: the generator's force
    ``FG``, none on a battery bus; ``powertrains/``); per node: battery energy E on arrival
    (before a stop's dwell). Charge-sustaining (``cyclic``): N columns, node N is node 0;
    else N + 1, with E_0 the start charge.

    The battery force F_B,k = (E_k - E_next - c_k) / ds_k, ``c_k`` the dwell drain at the
    segment's start stop (the auxiliary load at standstill; for a cyclic closure also the
    last stop's). It is eliminated where c_k = 0 and a column of its own, with the battery
    dynamics as a zero-cone row, where not (``FB[k] >= 0``)."""

    E: np.ndarray
    FM: np.ndarray
    Y: np.ndarray
    own: dict[str, np.ndarray]  # the sources' column groups, by name
    sources: tuple  # the problem's sources: the powertrain's, then the stops' (``powertrains/``, ``stops.py``)
    FB: np.ndarray  # (N,) column of F_B, -1 where eliminated
    ds_m: np.ndarray = field(repr=False)
    drain_kj: np.ndarray = field(repr=False)  # (N,) c_k
    cyclic: bool
    n: int
    powertrain: object = field(default=None, repr=False)  # its block (powertrains.Block)
    stop_energy: object = field(default=None, repr=False)  # what standing at the stops costs (stops.StopEnergy)
    floor_slack: int | None = None  # column by which every battery floor may fall (kJ; a diagnosis's), or None
    blocks: dict[str, slice] = field(default_factory=dict, repr=False)
    m: int = 0  # number of rows, set when the problem is built
    # x holds E - e_offset_kj; the window rows are scaled by window_scale (energy_offset.py)
    e_offset_kj: float = 0.0
    window_rows: np.ndarray | None = field(default=None, repr=False)
    window_scale: float = 1.0

    @property
    def FG(self) -> np.ndarray | None:
        """Columns of the generator force per segment (None without a generator)."""
        return self.own.get("FG")

    def own_values(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The quantities of the powertrain's own sources in a solution (SI; none but the
        generator's force, which ``forces_n`` gives, for the built-in powertrains)."""
        out: dict[str, np.ndarray] = {}
        for source in self.sources:
            out.update(source.values(self.own, x))
        return out

    @property
    def E_next(self) -> np.ndarray:
        """Column of the battery energy at each segment's end node."""
        k = np.arange(self.ds_m.size)
        return self.E[(k + 1) % self.E.size]

    def battery_force_kn(self, x: np.ndarray) -> np.ndarray:
        e = x[self.E]
        eliminated = (e[: self.ds_m.size] - x[self.E_next] - self.drain_kj) / self.ds_m
        return np.where(self.FB >= 0, x[np.maximum(self.FB, 0)], eliminated)

    def forces_n(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment forces (F_M, F_G, F_B) of a solution, in N (F_G zero without generator)."""
        f_g = np.zeros(self.ds_m.size) if self.FG is None else x[self.FG] * KN
        return x[self.FM] * KN, f_g, self.battery_force_kn(x) * KN

    def battery_start_j(self, x: np.ndarray) -> float:
        return (float(x[self.E[0]]) + self.e_offset_kj) * KJ

    def battery_on_arrival_j(self, x: np.ndarray) -> np.ndarray:
        """Battery energy on arrival at every node (N + 1 values) of a layout that is not
        cyclic (start charge given)."""
        if self.cyclic:
            raise InputError("a cyclic layout holds no arrival value at the last node")
        return (x[self.E] + self.e_offset_kj) * KJ

    def block(self, name: str) -> slice:
        """Rows of one family (e.g. ``"power_limits"``; the names are assemble's own)."""
        return self.blocks[name]

    def rows_of(self, families) -> np.ndarray:
        """Boolean mask over the rows: True in the given families."""
        mask = np.zeros(self.m, dtype=bool)
        for name in families:
            mask[self.blocks[name]] = True
        return mask


def power_split_columns(start: int, ds_m: np.ndarray, energy, powertrain,
                        explicit_fb: bool = False) -> tuple[dict, int]:
    """Column indices of E, F_M, y, the column groups of the sources (``powertrain``'s block's,
    then those ``energy``, the stops' ``StopEnergy``, brings) and F_B (where a column), from
    ``start``."""
    n = ds_m.size
    sources = (*powertrain.sources, *energy.sources)
    cols = {"E": start + np.arange(n if powertrain.cyclic else n + 1), "powertrain": powertrain,
            "cyclic": powertrain.cyclic, "own": {}, "sources": sources, "drain_kj": energy.per_segment_kj,
            "stop_energy": energy}
    start += cols["E"].size
    for name in ("FM", "Y"):
        cols[name] = start + np.arange(n)
        start += n
    for source in sources:
        for name, count in source.columns(n).items():
            cols["own"][name] = start + np.arange(count)
            start += count
    fb = np.full(n, -1, dtype=np.int64)
    has = np.ones(n, dtype=bool) if explicit_fb else energy.segment_active
    fb[has] = start + np.arange(int(has.sum()))
    cols["FB"] = fb
    return cols, start + int(has.sum())


@dataclass(eq=False)
class ScpLayout(_PowerSplitColumns):
    """The SCP problem: ``z = v^2`` and ``w <= sqrt(z)`` at every node that is not a stop
    (``z = 0`` at stops is eliminated), battery energy E, then per segment F_M, y, F_G and
    the travel time dt; per stop of ``tangent_waits`` (bool per stop) that waits on a
    timetable while the auxiliary load drains the battery, the driving time of the interval
    before as the wait counts it (``wait_s``, a lower bound of the true time:
    ``scp_problem.wait_rows``); with elastic budgets, extra time per interval."""

    z: np.ndarray = None
    w: np.ndarray = None
    dt: np.ndarray = None
    free_nodes: np.ndarray = None  # nodes that carry z and w
    z_of_node: np.ndarray = None  # column of z per node, -1 at stops
    w_of_node: np.ndarray = None
    n_nodes: int = 0
    extra_s: np.ndarray | None = None
    wait_s: np.ndarray | None = None  # (n_stops,) column per waiting stop, -1 where none

    @classmethod
    def of(cls, is_stop: np.ndarray, ds_m: np.ndarray, n_intervals: int, energy, powertrain,
           elastic: bool = False, floor_slack: bool = False, tangent_waits=None) -> "ScpLayout":
        n = ds_m.size
        free = np.flatnonzero(~is_stop)
        nf = free.size
        z_of_node = np.full(is_stop.size, -1, dtype=np.int64)
        z_of_node[free] = np.arange(nf)
        cols, start = power_split_columns(2 * nf, ds_m, energy, powertrain)
        dt = start + np.arange(n)
        start += n
        events = energy.events
        wait = np.full(events.dwell_s.size, -1, dtype=np.int64)
        if tangent_waits is not None and energy.variable and events.standing_power_w:
            on = events.waiting[np.asarray(tangent_waits, dtype=bool)[events.waiting]]
            wait[on] = start + np.arange(on.size)
            start += on.size
        extra = None
        if elastic:
            extra = start + np.arange(n_intervals)
            start += n_intervals
        if floor_slack:
            cols["floor_slack"] = start
            start += 1
        return cls(**cols, ds_m=ds_m, n=start, z=np.arange(nf), w=nf + np.arange(nf),
                   dt=dt, free_nodes=free, z_of_node=z_of_node, w_of_node=np.where(z_of_node >= 0, z_of_node + nf, -1),
                   n_nodes=is_stop.size, extra_s=extra, wait_s=wait)

    # Limit rows that bind at few nodes (a fraction of a percent on the built-in line): a
    # solver may leave out those far from binding, provided it checks them on every
    # solution. The power split, dynamics, schedule and cones always stay, and so does the
    # battery window: without it (even keeping node 0's) the interior-point method needs
    # twice the iterations (measured on the built-in line at 10 m and 2 m).
    SCREENABLE = ("em_torque", "power_limits", "deceleration", "speed_max", "speed_min")

    def screenable(self, deceleration: bool = True) -> np.ndarray:
        """Mask of the limit rows that may be left out (without the deceleration rows when
        the point they are judged at says little about single segments' braking)."""
        return self.rows_of(f for f in self.SCREENABLE if deceleration or f != "deceleration")

    def speeds_mps(self, x: np.ndarray) -> np.ndarray:
        """Node speeds of a solution (0 at stops)."""
        z = np.zeros(self.n_nodes)
        z[self.free_nodes] = x[self.z]
        return np.sqrt(np.maximum(z, 0.0))

    def speed_jacobian(self, x: np.ndarray):
        """``d speeds_mps(x) / d x`` (nodes x columns, sparse): ``1 / (2 v)`` on each z."""
        z = np.maximum(x[self.z], 0.0)
        with np.errstate(divide="ignore"):
            d = np.where(z > 0, 0.5 / np.sqrt(np.where(z > 0, z, 1.0)), 0.0)
        return sp.csr_matrix((d, (self.free_nodes, self.z)), shape=(self.n_nodes, x.size))

    def extra_time_s(self, x: np.ndarray) -> np.ndarray:
        """Elastic problems: the time each interval takes beyond its budget."""
        return x[self.extra_s]

    def point(self, v_mps: np.ndarray, forces_n) -> np.ndarray:
        """A point with node speeds ``v_mps`` and segment forces ``(F_M, F_G, F_B)`` in N
        (e.g. a guess of the optimum from a coarser grid); other variables (the powertrain's
        own sources but the generator's) are 0, the
        battery energy integrates F_B from 0 (the cyclic closure may miss)."""
        x = np.zeros(self.n)
        n_seg = self.ds_m.size
        f_m, f_g, f_b = (np.asarray(f, dtype=float) / KN for f in forces_n)
        for f in (f_m, f_g, f_b):
            if f.shape != (n_seg,):
                raise InputError(f"a segment force must have one value per segment ({n_seg}), got shape {f.shape}")
        x[self.z] = np.asarray(v_mps, dtype=float)[self.free_nodes] ** 2
        x[self.FM] = f_m
        if self.FG is not None:
            x[self.FG] = f_g
        e = -np.concatenate([[0.0], np.cumsum(self.ds_m * f_b + self.drain_kj)])
        x[self.E] = e[: self.E.size]
        x[self.FB[self.FB >= 0]] = f_b[self.FB >= 0]
        return x


@dataclass(eq=False)
class FixedSpeedLayout(_PowerSplitColumns):
    """The power split along a fixed speed profile: columns E, F_M, y, the sources' (F_G),
    F_B (every segment's a column), and the exact wheel-side data it was built from (SI)."""

    traction_n: np.ndarray = field(default=None, repr=False)  # demanded wheel force per segment
    em_min_n: np.ndarray = field(default=None, repr=False)  # exact range of F_M per segment
    em_max_n: np.ndarray = field(default=None, repr=False)

    @classmethod
    def of(cls, ds_m: np.ndarray, energy, powertrain) -> "FixedSpeedLayout":
        cols, n = power_split_columns(0, ds_m, energy, powertrain, explicit_fb=True)
        return cls(**cols, ds_m=ds_m, n=n)
