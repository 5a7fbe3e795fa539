"""Backward simulation of a time-domain cycle: can this vehicle follow it, sample by sample?

What a backward-simulation tool does (ADVISOR, FASTSim): for every time step, the speed
and acceleration of the trace give the wheel force the vehicle must deliver; the step is
followable when the EM torque and power limits, the EGU plus battery power (less the
battery loss) and the service-braking limit allow it. Friction brakes take any braking
beyond the EM. Per step, as those tools do: force F = (m + I/r^2) dv/dt + road + drag
at the mean of v^2; power F times the mean speed of the step (its energy over its time).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Cycle, Route, Vehicle
from ..model.physics import drag_coefficient_n_per_m2s2, mean_road_force_n, road_force_at_n

# Relative slack of the limits, so that round-off in a trace written with 4 decimals does
# not count as a miss (1e-4 of a limit is 1.8 N of force, 20 W of power).
SLACK = 1e-4


@dataclass
class BackwardReport:
    n_steps: int
    unfollowable: np.ndarray = field(repr=False)  # bool per step
    reason: np.ndarray = field(repr=False)  # str per step ("" when followable)
    time_s: np.ndarray = field(repr=False)  # start time of each step
    force_n: np.ndarray = field(repr=False)  # demanded wheel force per step
    power_w: np.ndarray = field(repr=False)  # demanded wheel power per step
    shortfall: np.ndarray = field(repr=False)  # relative excess over the binding limit

    @property
    def count(self) -> int:
        return int(self.unfollowable.sum())

    @property
    def followable(self) -> bool:
        return self.count == 0

    def summary(self) -> dict:
        bad = np.flatnonzero(self.unfollowable)
        reasons, counts = np.unique(self.reason[bad], return_counts=True)
        out = {
            "steps": self.n_steps,
            "unfollowable_samples": self.count,
            "unfollowable_time_s": float(np.sum(np.diff(np.append(self.time_s, self.time_s[-1]))[bad])) if bad.size else 0.0,
            "by_limit": {str(r): int(c) for r, c in zip(reasons, counts)},
        }
        if bad.size:
            worst = bad[np.argmax(self.shortfall[bad])]
            out.update(first_time_s=float(self.time_s[bad[0]]), worst_time_s=float(self.time_s[worst]),
                       worst_limit=str(self.reason[worst]), worst_excess_percent=100 * float(self.shortfall[worst]))
        return out

    def describe(self) -> str:
        s = self.summary()
        if not s["unfollowable_samples"]:
            return f"followable at all {s['steps']} steps"
        limits = ", ".join(f"{k}: {v}" for k, v in s["by_limit"].items())
        return (f"{s['unfollowable_samples']} of {s['steps']} steps not followable ({s['unfollowable_time_s']:.0f} s; {limits}); "
                f"worst at {s['worst_time_s']:.0f} s, {s['worst_limit']} exceeded by {s['worst_excess_percent']:.1f} %")


def backward_simulate(cycle: Cycle, vehicle: Vehicle, grade_percent: np.ndarray | None = None,
                      route: Route | None = None) -> BackwardReport:
    """Check every step of ``cycle``: on ``route`` (its grade under the bus, the cycle's
    distance measured from the route's first stop, the road force the exact mean over each
    step's distance), or with ``grade_percent`` per step (default flat)."""
    veh = vehicle
    t, v = cycle.time_s, cycle.speed_mps
    dt = np.diff(t)
    a = np.diff(v) / dt
    n = dt.size
    payload = np.zeros(n)
    if route is not None:
        s = route.stop_positions_m[0] + cycle.distance_m
        g = route.grade_over(s)
        j = np.clip(np.searchsorted(route.stop_positions_m, 0.5 * (s[:-1] + s[1:]), side="right") - 1, 0,
                    route.n_intervals - 1)
        payload = route.payload_kg[j]  # on board over the interval the step is in
        road = mean_road_force_n(veh, g, veh.mass_kg + payload)
    else:
        grade = np.zeros(n) if grade_percent is None else np.asarray(grade_percent, dtype=float)
        road = road_force_at_n(veh, grade)
    force = (veh.effective_mass_kg + payload) * a + road + drag_coefficient_n_per_m2s2(veh) * 0.5 * (v[:-1] ** 2 + v[1:] ** 2)
    power = force * 0.5 * (v[:-1] + v[1:])
    checks = [  # (name, demanded, limit) with the step unfollowable when demanded > limit
        ("EM torque", force, np.full(n, veh.em_force_max_n)),
        ("EM power", power, np.full(n, veh.em_power_max_w)),
        (f"{veh.kind.sources_name} power", power, np.full(n, veh.wheel_power_max_w)),
        ("service braking", -a, np.full(n, veh.decel_max_mps2)),
    ]
    shortfall = np.zeros(n)
    reason = np.full(n, "", dtype=object)
    for name, demand, limit in checks:
        excess = np.where(np.isfinite(limit), demand / limit - 1.0, -np.inf)
        worse = (excess > SLACK) & (excess > shortfall)
        shortfall = np.where(worse, excess, shortfall)
        reason = np.where(worse, name, reason)
    return BackwardReport(n_steps=n, unfollowable=shortfall > SLACK, reason=reason, time_s=t[:-1],
                          force_n=force, power_w=power, shortfall=shortfall)
