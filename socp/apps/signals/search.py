"""Solve a route with traffic signals, each passed on green (docs/method.md, section 9).

1. The route is solved without its signals, on the same timetable: its objective is what
   the signals are priced against, its passing times the targets of the choice (where that
   solve fails, the route without its timetable, noted in the result).
2. The windows are chosen as a whole (``paths.choose``: a shortest path over the reachable
   (signal, window, pass or halt)), and the route is solved once with them; a recorded
   trip's own windows (``hints``) are solved too, and the better result kept.
3. The choice is improved only where the optimum presses on an edge: a pass at its green
   start tries the window before and a halt, a pass at its green end the window after, a
   halt a pass; the other signals keep their choice where it still fits around the change
   (else the rest is re-planned), each change is solved from the best profile so far and
   kept when the objective falls. A kind of change that
   lost ``KIND_LOSSES`` times in a row is not tried again in that round.

Where no plan is feasible on the grid, the refusal is checked on a finer grid first (the
grid's fastest profile is slower than the road's), and names the signal that binds.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ...core.evaluate import figures
from ...core.result import Result, node_times_s, schedule_dwell_s
from ...core.signal_report import SignalReport, SignalTrial
from ...core.signals import objective_mj, passing_times_s, signal_table, timed_reference
from ...errors import ScheduleError, SocpError
from ...model import InputError, Route, SignalPlan, Vehicle, make_grid
from ...model.signals import GREEN_MARGIN_S
from .paths import Choice, Unreachable, choose
from .reach import reach

# A passing time this close to its aimed window's edge (s) counts as pressing on it.
EDGE_S = 0.05
# At most this many trial solves (each a full SCP solve), the first choice included.
MAX_TRIALS = 40
# A kind of change (a halt passed, a pass halted, a neighbouring window) that lost this many
# times in a row is not tried again in that round: whether halting pays is mostly the
# vehicle's (idle fuel against a stop's kinetic energy), alike at every signal.
KIND_LOSSES = 3
# A refusal on the grid is checked on one this many times finer (at least FINE_DS_M)
FINE_FACTOR = 4
FINE_DS_M = 1.0
# the time figures of a summary that count work: summed over every solve of the choice
WORK_TIMES = ("assembly_time_s", "clarabel_time_s", "clarabel_setup_time_s", "update_time_s")


class SignalWindowError(ScheduleError):
    """No choice of green windows can be met; ``signal`` (0-based) is the one that binds,
    ``grid_only`` whether a finer grid reaches one (the grid's fastest profile is the cause)."""

    def __init__(self, message: str, signal: int | None, grid_only: bool = False):
        super().__init__(message, [])
        self.signal = signal
        self.grid_only = grid_only


@dataclass
class SignalsResult(Result):
    """The best trial's result; its summary's time figures are the work of every solve made
    to choose the windows (the route without the signals and each trial), as its
    ``solve_time_s`` is their wall time, not those of the one solve that was kept."""

    work: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, result: Result, work: dict) -> "SignalsResult":
        return cls(**{f.name: getattr(result, f.name) for f in dataclasses.fields(Result) if f.init}, work=work)

    def summary(self, *args, **kwargs) -> dict:
        return {**super().summary(*args, **kwargs), **self.work}


def solve_with_signals(route: Route, vehicle: Vehicle, ds: float, solve, progress=None,
                       hints=(), reuse: SignalPlan | None = None) -> Result:
    """Solve ``route`` (which carries signals) with each signal passed on green.

    ``solve(route, v_ref)`` solves one route (``v_ref`` None: the caller's own first
    reference); ``progress.say(text)``, if the progress object has it, hears of each trial;
    ``hints``: ``(SignalPlan, why)`` pairs to solve beside the first choice (a recorded
    trip's own windows); ``reuse``: a plan kept as it is when it solves (a neighbouring
    case's in a sweep), without a search. Returns the best result, with
    ``result.signal_report``."""
    begin = time.perf_counter()
    work = dict.fromkeys(WORK_TIMES, 0.0)
    choosing = [0.0]

    def timed_solve(planned: Route, v_ref) -> Result:  # the caller's solve, its work added up
        result = solve(planned, v_ref)
        times = result.summary(reference=False, sensitivities=False)
        for key in WORK_TIMES:
            work[key] += times[key]
        return result

    base = route.without_signal_plan()
    sig = base.signals
    # the price of the signals is against the same timetable without them; where that does
    # not solve, the route without its timetable still gives the choice its targets
    free = timed_solve(dataclasses.replace(base, signals=None, timetable=True), None)
    notes, timetabled = [], free
    if not free.ok and not base.timetable:
        untimed = timed_solve(dataclasses.replace(base, signals=None), None)
        if untimed.ok:
            notes.append(f"the price of the signals is against the route without them and without its timetable: "
                         f"on its timetable it ended {free.status}")
            free = untimed
    if not free.ok:
        return free
    target = passing_times_s(free.grid, free.speed_mps, sig.position_m)
    tic = time.perf_counter()
    where = reach(base, vehicle, ds)

    def plan_for(force=None) -> Choice | Unreachable:
        tic = time.perf_counter()
        found = choose(where, target, force)
        choosing[0] += time.perf_counter() - tic
        return found

    def changed(plan: SignalPlan, i: int, force) -> Choice | Unreachable:
        """``plan`` with signal ``i`` changed as ``force`` says, the others kept where they
        still fit around it, else re-planned."""
        kept = {k: (plan.window[k], plan.halt[k]) for k in range(sig.n) if k != i}
        found = plan_for({**kept, i: force})
        return found if isinstance(found, Choice) else plan_for({i: force})

    first = plan_for()
    choosing[0] = time.perf_counter() - tic  # the reachability is part of the first choice
    if isinstance(first, Unreachable):
        raise _refusal(base, vehicle, ds, first, target)
    trials: list[SignalTrial] = []
    tried: set[str] = set()

    def attempt(choice: Choice, start: Result, why: str) -> Result | None:
        candidate = choice.plan
        tried.add(candidate.describe(sig))
        if hasattr(progress, "say"):
            progress.say(f"signals, trial {len(trials) + 1}: {why}")
        for tangent in (False, True):
            try:
                planned = base.with_signal_plan(candidate)
                result = timed_solve(planned, timed_reference(make_grid(planned, ds), start, choice.aim_s))
            except (SocpError, InputError) as exc:  # InputError: a halt left with no time before or after it
                trials.append(SignalTrial(candidate.describe(sig), why + (" (tangent rows)" if tangent else ""),
                                          f"infeasible: {exc}"[:300]))
                return None
            if tangent or result.ok or not _only_signals_failed(result):
                break
            # the time cone was slack where the bus must wait for green: the earliest-passing
            # rows again, with tangents, from where this solve ended
            candidate = dataclasses.replace(candidate, tangent=tuple(not h for h in candidate.halt))
            start = result
        if result.ok:
            trials.append(SignalTrial(candidate.describe(sig), why, f"objective {objective_mj(result):.6f} MJ",
                                      objective_mj(result)))
            return result
        trials.append(SignalTrial(candidate.describe(sig), why, f"not kept: {result.status}"))
        return None

    best, plan = None, first.plan
    reused = None if reuse is None else plan_for(dict(enumerate(zip(reuse.window, reuse.halt))))
    if isinstance(reused, Choice):
        best = attempt(reused, free, "the neighbouring case's windows")
        plan = reused.plan if best is not None else plan
    keep_reused = best is not None  # a neighbour's plan that solves is kept as it is
    for choice, why in ([] if best is not None else [(first, "the shortest path over the reachable windows")] + [
            (plan_for(dict(enumerate(zip(h.window, h.halt)))), why) for h, why in hints]):
        if isinstance(choice, Unreachable):
            trials.append(SignalTrial("", why, f"unreachable on this grid at {sig.describe(choice.signal)}"))
            continue
        if choice.plan.describe(sig) in tried:
            continue
        result = attempt(choice, free, why)
        if result is not None and (best is None or objective_mj(result) < objective_mj(best)):
            best, plan = result, choice.plan
    if best is None:
        # the plan cannot be met as a whole (the reachable spans are bounds, not a proof):
        # each signal's choice changed in turn, the others kept where they fit
        first_outcome = next((t.outcome for t in trials if t.why == "the shortest path over the reachable windows"),
                             trials[0].outcome)
        for i, force, why in _changes(sig, first.plan, None):
            if best is not None or len(trials) >= MAX_TRIALS:
                break
            choice = changed(first.plan, i, force)
            if isinstance(choice, Choice) and choice.plan.describe(sig) not in tried:
                best = attempt(choice, free, why)
                plan = choice.plan if best is not None else plan
        if best is None and not timetabled.ok:  # the cause is the timetable, not the windows
            timetabled.notes.append(
                f"no choice of the signals' windows solved ({first_outcome}); the route without its signals, on the "
                f"same timetable, ends {timetabled.status} too: the cause lies there, not in the windows")
            return timetabled
        if best is None:
            raise ScheduleError(f"the signals' green windows chosen as a whole ({first.plan.describe(sig)}) cannot all "
                                f"be met ({first_outcome}), nor with any one signal's choice changed", [])
    improved = not keep_reused
    while improved and len(trials) < MAX_TRIALS:
        improved = False
        passing = passing_times_s(best.grid, best.speed_mps)
        losses = dict.fromkeys(("pass", "halt", "window"), 0)  # straight losses of each kind of change
        for i, force, why in _changes(sig, plan, passing):
            kind = force if isinstance(force, str) else "window"
            if len(trials) >= MAX_TRIALS:
                break
            if losses[kind] >= KIND_LOSSES:
                continue
            choice = changed(plan, i, force)
            if isinstance(choice, Unreachable) or choice.plan.describe(sig) in tried:
                continue
            result = attempt(choice, best, why)
            if result is not None and objective_mj(result) < objective_mj(best) - 1e-9 * abs(objective_mj(best)):
                best, plan, improved = result, choice.plan, True
                break
            losses[kind] += 1

    best.signal_report = SignalReport(
        signals=signal_table(best.grid, best.speed_mps), objective_without_mj=objective_mj(free),
        objective_mj=objective_mj(best), figures_without=figures(free.grid, vehicle, free.optimum), trials=trials,
        time_s=time.perf_counter() - begin, choice_time_s=choosing[0], without_m=free.distance_m,
        without_mps=free.speed_mps,
        without_time_s=node_times_s(free.grid, free.speed_mps, schedule_dwell_s(free.grid, free.speed_mps)))
    best.solve_time_s = time.perf_counter() - begin
    best.notes.extend(notes)
    return SignalsResult.of(best, work)


def _only_signals_failed(result: Result) -> bool:
    ver = result.optimum.verification
    return result.converged and ver is not None and [c.name for c in ver.failed()] == ["signals passed on green"]


def _changes(sig, plan: SignalPlan, passing: np.ndarray | None):
    """Step 3's changes ``(signal, force, why)`` (module docstring), ``force`` as
    ``paths.options`` takes it; with ``passing`` None, every signal's alternatives."""
    for i in range(sig.n):
        w = plan.window[i]
        if plan.halt[i]:
            yield i, "pass", f"signal {i + 1}: pass instead of halting"
            continue
        a, b = sig.aimed_window(i, w)
        t = None if passing is None else passing[i]
        if t is None or t - a < EDGE_S:
            if w > 0:
                yield i, w - 1, f"signal {i + 1} passes at its green start: the window before"
            yield i, "halt", f"signal {i + 1}: halt at the line, leave at its green start"
        if t is None or b - t < EDGE_S:
            yield i, w + 1, f"signal {i + 1} passes at its green end: the window after"


def _refusal(route: Route, vehicle: Vehicle, ds: float, why: Unreachable, target: np.ndarray) -> SignalWindowError:
    """The error for a route no plan fits on the grid: the signal that binds and its span,
    and whether a finer grid (closer to the road's own fastest profile) finds a plan."""
    sig = route.signals
    i = why.signal
    fine_ds = max(FINE_DS_M, ds / FINE_FACTOR)
    fine = choose(reach(route, vehicle, fine_ds), target) if fine_ds < ds else why
    span = (f"the bus can pass it no earlier than {why.earliest_s:.1f} s (its fastest profile from the timetable "
            f"departure) and no later than {why.latest_s:.1f} s (to make the next stop on time)"
            if np.isfinite(why.earliest_s) else "the vehicle cannot get there")
    greens = _windows_text(sig, i, why.earliest_s, why.latest_s)
    if isinstance(fine, Choice):
        return SignalWindowError(
            f"{sig.describe(i)}: no green window can be reached in {route.interval_name(why.interval)} on this grid "
            f"(ds {ds:g} m): {span}, and no green of the signal lies there with {GREEN_MARGIN_S:g} s to spare "
            f"(its greens: {greens}); on a grid of ds {fine_ds:g} m one can, since a coarse grid's fastest profile is "
            f"slower than the road's", i, grid_only=True)
    checked = f" (checked on a grid of ds {fine_ds:g} m too)" if fine_ds < ds else ""
    return SignalWindowError(
        f"{sig.describe(i)}: no green window can be reached in {route.interval_name(why.interval)}: {span}, and no "
        f"green of the signal lies in that span with {GREEN_MARGIN_S:g} s to spare, given the windows the signals "
        f"before it allow (its greens: {greens}){checked}; a longer budget or a different signal timing is needed", i)


def _windows_text(sig, i: int, lo: float, hi: float) -> str:
    lo = lo if np.isfinite(lo) else 0.0
    hi = hi if np.isfinite(hi) else lo
    near = sig.windows_meeting(i, lo - sig.cycle_s[i], hi + sig.cycle_s[i])
    return ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in (sig.window(i, n) for n in near)) or "none near"


__all__ = ["EDGE_S", "MAX_TRIALS", "SignalWindowError", "SignalsResult", "WORK_TIMES", "solve_with_signals"]
