"""What the DP check returns: :class:`DPResult`, the DP optimum on the node grid and its figures."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...core.evaluate import Evaluation
from ...core.verify import Verification
from ...model import Grid
from ...model.units import KWH_J


@dataclass
class DPResult:
    """The DP optimum on the node grid (SI arrays) and its figures.

    ``objective*`` are the powertrain's own objective (its headline figure, ``objective_key``
    of ``Result.summary``, in ``objective_unit``) of the same three drives as ``fuel*``: the
    exact split of the DP profile, the DP's own split, the stretched profile."""

    fuel_mj: float  # exact optimal power split for the DP speed profile (evaluate_profile); 0 without generator
    fuel_own_split_mj: float  # the DP's own power split, exactly recomputed by verify
    value_mj: float  # the DP's backward value at the start, less sum mu_j t_j (interpolated estimate), MJ of objective
    fuel_stretched_mj: float  # DP profile slowed uniformly per interval to use each budget exactly (exact split)
    objective: float  # the powertrain's objective of the exact split (e.g. hydrogen kg, battery energy kWh)
    objective_own_split: float
    objective_stretched: float
    objective_key: str  # its key in the figures (Result.summary)
    objective_label: str  # "fuel", "hydrogen", "battery energy", "energy cost"
    objective_unit: str
    v_mps: np.ndarray = field(repr=False)  # (N+1,) node speeds
    f_m_n: np.ndarray = field(repr=False)  # (N,) DP's own split
    f_g_n: np.ndarray = field(repr=False)
    f_b_n: np.ndarray = field(repr=False)
    battery_j: np.ndarray = field(repr=False)  # (N+1,) battery energy of the own split, on arrival at each node
    interval_times_s: np.ndarray = field(repr=False)
    budget_s: np.ndarray = field(repr=False)
    mu_w: np.ndarray = field(repr=False)  # time multiplier per interval (J of objective per s)
    n_speed: int  # uniform speed levels 0..top speed limit (nodes add their own limits)
    n_battery: int  # relative battery-energy grid points over [battery_low_j, battery_high_j] (0: speed only)
    battery_step_j: float
    battery_range_j: float  # half-width of the battery grid (charge-sustaining), or its larger side
    battery_low_j: float  # the battery grid's ends, relative to the start (0, 0 for speed only)
    battery_high_j: float
    battery_state: bool  # False: the speed-only DP (a battery-electric bus whose window cannot bind)
    states_note: str  # why the DP has the states it has
    range_touched: bool  # the own split's Delta reaches a bound of the grid that is not the window's
    max_levels: int  # largest number of speed levels at one node
    n_nodes: int
    ds_m: float  # mean segment length
    battery_swing_j: float  # max - min battery energy of the own split (after the dwells' drains too)
    end_gap_j: float  # Delta_N of the forward pass less its end target (a deficit only, where the start is given)
    n_dp_solves: int  # DP passes (backward + forward) used by the multiplier search
    run_time_s: float  # wall time of solve_dp, exact evaluation included, numba compilation not
    compile_time_s: float  # numba compilation (or loading it from the cache) before the run
    has_generator: bool
    objective_per_j: float  # the objective's unit per J of the DP's objective (mu, slack cost)
    own_verification: Verification = field(repr=False)
    evaluation: Evaluation = field(repr=False)
    stretched: Evaluation = field(repr=False)  # the stretched profile, driven exactly
    grid: Grid = field(repr=False)

    @property
    def verified(self) -> bool:
        """Both the own split and the re-solved split pass the exact verification."""
        return bool(self.own_verification.ok and self.evaluation.verified)

    @property
    def stretched_verified(self) -> bool:
        return self.stretched.verified

    @property
    def slack_s(self) -> np.ndarray:
        return self.budget_s - self.interval_times_s

    @property
    def slack_fuel_mj(self) -> float:
        """First-order cost of the unused time, sum_j mu_j slack_j (MJ of the DP's objective:
        fuel, fuel-equivalent or battery energy)."""
        return float(np.sum(self.mu_w * self.slack_s)) / 1e6

    @property
    def slack_objective(self) -> float:
        """The same in the objective's unit."""
        return float(np.sum(self.mu_w * self.slack_s)) * self.objective_per_j

    def summary(self) -> dict:
        fuel = (lambda x: x) if self.has_generator else (lambda x: None)  # noqa: E731 - a battery bus burns none
        return {
            "objective": self.objective,
            "objective_own_split": self.objective_own_split,
            "objective_stretched": self.objective_stretched,
            "objective_key": self.objective_key,
            "objective_label": self.objective_label,
            "objective_unit": self.objective_unit,
            "fuel_mj": fuel(self.fuel_mj),
            "fuel_own_split_mj": fuel(self.fuel_own_split_mj),
            "value_mj": self.value_mj,
            "fuel_stretched_mj": fuel(self.fuel_stretched_mj),
            "verified": self.verified,
            "stretched_verified": self.stretched_verified,
            "own_split_verified": bool(self.own_verification.ok),
            "own_split_check": self.own_verification.describe(),
            "interval_times_s": self.interval_times_s.tolist(),
            "budget_s": self.budget_s.tolist(),
            "slack_s": self.slack_s.tolist(),
            "mu_kw": (self.mu_w / 1e3).tolist(),
            "slack_fuel_mj": self.slack_fuel_mj,
            "slack_objective": self.slack_objective,
            "n_speed": self.n_speed,
            "battery_state": self.battery_state,
            "states": self.states_note,
            "n_battery": self.n_battery,
            "battery_step_kj": self.battery_step_j / 1e3,
            "battery_range_kwh": self.battery_range_j / KWH_J,
            "battery_grid_kwh": [self.battery_low_j / KWH_J, self.battery_high_j / KWH_J],
            "range_touched": self.range_touched,
            "max_levels_per_node": self.max_levels,
            "nodes": self.n_nodes,
            "ds_m": self.ds_m,
            "battery_swing_kwh": self.battery_swing_j / KWH_J,
            "end_gap_kj": self.end_gap_j / 1e3,
            "max_speed_kmh": float(np.max(self.v_mps)) * 3.6,
            "n_dp_solves": self.n_dp_solves,
            "run_time_s": self.run_time_s,
            "compile_time_s": self.compile_time_s,
        }


__all__ = ["DPResult"]
