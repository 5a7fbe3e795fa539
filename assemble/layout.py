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

from ..model.units import KJ, KN


@dataclass(eq=False)
class _PowerSplitColumns:
    """Per segment: EM wheel force F_M (mean over the segment), its electric demand y,
    EGU force F_G; per node: battery energy E (node N is node 0, charge balance). The
    battery force F_B has a column (``FB``) or is eliminated (``FB is None``):
    F_B,k = (E_k - E_k+1) / ds_k."""

    E: np.ndarray
    FM: np.ndarray
    Y: np.ndarray
    FG: np.ndarray
    FB: np.ndarray | None
    ds_m: np.ndarray = field(repr=False)
    n: int
    blocks: dict[str, slice] = field(default_factory=dict, repr=False)
    m: int = 0  # number of rows, set when the problem is built

    def battery_force_kn(self, x: np.ndarray) -> np.ndarray:
        if self.FB is not None:
            return x[self.FB]
        e = x[self.E]
        return (e - np.roll(e, -1)) / self.ds_m

    def forces_n(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment forces (F_M, F_G, F_B) of a solution, in N."""
        return x[self.FM] * KN, x[self.FG] * KN, self.battery_force_kn(x) * KN

    def battery_start_j(self, x: np.ndarray) -> float:
        return float(x[self.E[0]]) * KJ

    def block(self, name: str) -> slice:
        """Rows of one family (e.g. ``"power_limits"``; the names are assemble's own)."""
        return self.blocks[name]

    def rows_of(self, families) -> np.ndarray:
        """Boolean mask over the rows: True in the given families."""
        mask = np.zeros(self.m, dtype=bool)
        for name in families:
            mask[self.blocks[name]] = True
        return mask


@dataclass(eq=False)
class ScpLayout(_PowerSplitColumns):
    """The SCP problem: ``z = v^2`` and ``w <= sqrt(z)`` at every node that is not a stop
    (``z = 0`` at stops is eliminated), battery energy E, then per segment F_M, y, F_G and
    the travel time dt; with elastic budgets, extra time per interval."""

    z: np.ndarray = None
    w: np.ndarray = None
    dt: np.ndarray = None
    free_nodes: np.ndarray = None  # nodes that carry z and w
    z_of_node: np.ndarray = None  # column of z per node, -1 at stops
    w_of_node: np.ndarray = None
    n_nodes: int = 0
    extra_s: np.ndarray | None = None

    @classmethod
    def of(cls, is_stop: np.ndarray, ds_m: np.ndarray, n_intervals: int, elastic: bool = False) -> "ScpLayout":
        n = ds_m.size
        free = np.flatnonzero(~is_stop)
        nf = free.size
        z_of_node = np.full(is_stop.size, -1, dtype=np.int64)
        z_of_node[free] = np.arange(nf)
        cols = {}
        start = 2 * nf
        for name in ("E", "FM", "Y", "FG", "dt"):
            cols[name] = start + np.arange(n)
            start += n
        extra = None
        if elastic:
            extra = start + np.arange(n_intervals)
            start += n_intervals
        return cls(E=cols["E"], FM=cols["FM"], Y=cols["Y"], FG=cols["FG"], FB=None, ds_m=ds_m, n=start,
                   z=np.arange(nf), w=nf + np.arange(nf), dt=cols["dt"], free_nodes=free, z_of_node=z_of_node,
                   w_of_node=np.where(z_of_node >= 0, z_of_node + nf, -1), n_nodes=is_stop.size, extra_s=extra)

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

    def extra_time_s(self, x: np.ndarray) -> np.ndarray:
        """Elastic problems: the time each interval takes beyond its budget."""
        return x[self.extra_s]

    def point(self, v_mps: np.ndarray, forces_n) -> np.ndarray:
        """A point with node speeds ``v_mps`` and segment forces ``(F_M, F_G, F_B)`` in N
        (e.g. a guess of the optimum from a coarser grid); other variables are 0, the
        battery energy integrates F_B from 0 (the cyclic closure may miss)."""
        x = np.zeros(self.n)
        n_seg = self.ds_m.size
        f_m, f_g, f_b = (np.asarray(f, dtype=float) / KN for f in forces_n)
        for f in (f_m, f_g, f_b):
            if f.shape != (n_seg,):
                raise ValueError(f"a segment force must have one value per segment ({n_seg}), got shape {f.shape}")
        x[self.z] = np.asarray(v_mps, dtype=float)[self.free_nodes] ** 2
        x[self.FM], x[self.FG] = f_m, f_g
        x[self.E] = -np.concatenate([[0.0], np.cumsum(self.ds_m * f_b)[:-1]])
        return x


@dataclass(eq=False)
class FixedSpeedLayout(_PowerSplitColumns):
    """The power split along a fixed speed profile: columns E, F_M, y, F_G, F_B per
    segment, and the exact wheel-side data it was built from (SI)."""

    traction_n: np.ndarray = field(default=None, repr=False)  # demanded wheel force per segment
    em_min_n: np.ndarray = field(default=None, repr=False)  # exact range of F_M per segment
    em_max_n: np.ndarray = field(default=None, repr=False)

    @classmethod
    def of(cls, ds_m: np.ndarray) -> "FixedSpeedLayout":
        n = ds_m.size
        k = np.arange(n)
        E, FM, Y, FG, FB = (i * n + k for i in range(5))
        return cls(E=E, FM=FM, Y=Y, FG=FG, FB=FB, ds_m=ds_m, n=5 * n)
