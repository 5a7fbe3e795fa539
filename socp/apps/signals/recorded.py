"""The windows a recorded trip itself used: for each run of a route made from cycles, the
green window it passed each signal in, and whether it stood at the line before (a halt).
The search solves these beside its own choice (``search.solve_with_signals``, ``hints``)."""

from __future__ import annotations

import numpy as np

from ...model import CycleRoute, SignalPlan
from ...model.units import KMH

# A run that stood still this close before a signal (m) waited at its line: a halt.
QUEUE_M = 30.0


def recorded_plans(cr: CycleRoute, standstill_kmh: float = 1.0) -> list[tuple[SignalPlan, str]]:
    """One ``(plan, why)`` per run of ``cr`` (distinct plans only), on the route's clock:
    each run's time inside an interval is scaled to the interval's budget from its
    timetable departure (for one run, the route's clock is the run's own)."""
    route = cr.route
    sig = route.signals
    depart = route.timetable_departures_s()
    j_of = route.signal_interval()
    out, seen = [], set()
    for r, (cycle, rs) in enumerate(zip(cr.cycles, cr.run_stops)):
        s = np.interp(cycle.distance_m, rs.position_m, route.stop_positions_m)  # aligned to the route's stops
        t, v = cycle.time_s, cycle.speed_mps
        windows, halts = [], []
        for i in range(sig.n):
            p, j = sig.position_m[i], j_of[i]
            k = int(np.searchsorted(s, p))  # first sample at or past the signal
            if k >= s.size:
                return out
            t_run = float(np.interp(p, s[max(k - 1, 0):k + 1], t[max(k - 1, 0):k + 1])) if k else float(t[0])
            leave, arrive = rs.departure_s[j], rs.arrival_s[j + 1]
            t_route = depart[j] + (t_run - leave) * route.budget_s[j] / max(arrive - leave, 1e-9)
            near = (s > p - QUEUE_M) & (s <= p) & (t > leave) & (t < t_run)
            halts.append(bool(np.any(v[near] < standstill_kmh * KMH)))
            windows.append(int(sig.window_at(i, t_route)))
        plan = SignalPlan(window=tuple(windows), halt=tuple(halts))
        if plan.describe(sig) not in seen:
            seen.add(plan.describe(sig))
            out.append((plan, f"the windows run {r + 1} of the recorded trip used"))
    return out


__all__ = ["QUEUE_M", "recorded_plans"]
