"""Drive a given speed profile exactly: optimal power split, exact figures, verification.

This is the classical backward approach (speed fixed, power split optimised, solved as
an exact convex problem) and the last step of every SCP solve: the optimum's speed is
re-driven with exact limits and losses so that what is reported is exactly drivable.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..assemble import build_fixed_speed_problem
from ..assemble.fixed_speed import warm_point
from ..model import Grid, Vehicle
from ..model.physics import (
    drag_coefficient_n_per_m2s2, em_force_bounds_n, em_node_forces_n, segment_times_s, source_force_max_n,
    traction_force_n,
)
from ..model.stops import stop_events
from ..model.units import KWH_J

from ..errors import InputError, SolverError
from . import stops
from .conic import solve_once
from .polish import first_guess, polish
from .tight_split import tightened_em_force_n
from .verify import REL_TOL, Verification, limit_around, rated_power_w, verify


@dataclass
class Evaluation:
    """A speed profile driven exactly by the vehicle (SI units)."""

    v_mps: np.ndarray  # (N+1,) node speeds
    drivable: bool
    reason: str  # why not drivable ("" when drivable)
    f_m_n: np.ndarray | None = field(default=None, repr=False)  # (N,) EM wheel force
    f_g_n: np.ndarray | None = field(default=None, repr=False)
    f_b_n: np.ndarray | None = field(default=None, repr=False)
    f_t_n: np.ndarray | None = field(default=None, repr=False)  # demanded traction force
    battery_j: np.ndarray | None = field(default=None, repr=False)  # (N+1,)
    # the quantities of the powertrain's own sources (SI, by name; none for the built-in ones)
    own: dict = field(default_factory=dict, repr=False)
    verification: Verification | None = None
    solve_time_s: float = 0.0  # wall time of the whole evaluation
    clarabel_time_s: float = 0.0  # of which Clarabel's solve()
    clarabel_setup_time_s: float = 0.0  # and Clarabel's set-up of the solver
    note: str = ""  # how the power split was obtained, when not by a clean fixed-speed solve
    # the polish from the SCP's split (``POLISH``): "" not tried, "accepted", or "fell back: why"
    polish: str = ""

    @property
    def verified(self) -> bool:
        """Drivable and passed the exact re-check: the only state reported as a success."""
        return self.drivable and self.verification is not None and self.verification.ok


def figures(grid: Grid, vehicle: Vehicle, ev: Evaluation) -> dict:
    """The paper's Table IV figures and the contract's summary numbers for one profile."""
    v = ev.v_mps
    dt = segment_times_s(grid, v)
    pieces = grid.interval_sums(dt)
    driving = float(dt.sum())
    at_stops = stop_events(grid).standing_s(dt)
    standing = float(at_stops.sum())
    dist = grid.length_m
    f_t = traction_force_n(vehicle, grid, v * v)
    drag = drag_coefficient_n_per_m2s2(vehicle) * 0.5 * (v[:-1] ** 2 + v[1:] ** 2)
    out = {
        "distance_m": dist,
        "driving_time_s": driving,
        "total_time_s": driving + standing,
        "interval_times_s": route_interval_times_s(grid, pieces, at_stops).tolist(),
        "drag_energy_kwh": float(np.sum(drag * grid.ds_m)) / KWH_J,
        "max_speed_kmh": float(v.max()) * 3.6,
        "mean_speed_kmh": dist / driving * 3.6 if driving > 0 else 0.0,
        "drivable": ev.drivable,
    }
    if grid.route.signal_plan is not None:  # halts split intervals: their pieces' driving times
        out["piece_times_s"] = pieces.tolist()
    if ev.drivable:
        ver = ev.verification
        used_j = float(ev.battery_j[0]) - ver.battery_end_j  # chemical, dwell drains included
        eta = vehicle.em_efficiency
        regen = -np.minimum(eta * ev.f_m_n, 0.0)  # electric force the EM gives back when braking
        out.update(
            braking_energy_kwh=float(np.sum((ev.f_m_n - f_t) * grid.ds_m)) / KWH_J,
            regenerated_energy_kwh=float(np.sum(regen * grid.ds_m)) / KWH_J,
            auxiliary_energy_kwh=vehicle.auxiliary_power_w * (driving + standing) / KWH_J,
            battery_energy_start_kwh=float(ev.battery_j[0]) / KWH_J,
            battery_energy_used_kwh=used_j / KWH_J,
            energy_kwh_per_km=(ver.fuel_j + used_j) / KWH_J / (dist / 1e3),
            verified=ver.ok,
            max_violation=ver.max_violation,
        )
        out.update(stops.accounting(grid, vehicle).figures(grid, vehicle, ev, used_j))  # fuel, hydrogen, cost
    else:
        out["reason"] = ev.reason
    return out


def route_interval_times_s(grid: Grid, pieces_s: np.ndarray, standing_s: np.ndarray) -> np.ndarray:
    """Per interval of the route as given (a halt at a red signal, a stop of the grid's
    route, splits one in two pieces): its pieces' driving times and the halts' waits."""
    halt = np.asarray(grid.route.signal_stop, bool)
    if not halt.any():
        return pieces_s
    own = np.cumsum(~halt)[:-1] - 1  # the route's interval of each piece (and of the stop it starts at)
    return (np.bincount(own, weights=pieces_s, minlength=own[-1] + 1)
            + np.bincount(own[halt[:-1]], weights=standing_s[:-1][halt[:-1]], minlength=own[-1] + 1))


def _local_reason(grid: Grid, vehicle: Vehicle, v: np.ndarray, problem) -> str:
    """Name the first place where the demanded force cannot be delivered at all."""
    s = grid.s_m + grid.route.stop_positions_m[0]
    # excesses within the verification tolerance are round-off of a solver, not a violation; the
    # route's own limit at each node (the lower where it steps there), as the verification has it
    route = grid.route
    limit = np.where(grid.is_stop, 0.0, limit_around(route.speed_limit_positions_m, route.speed_limit_mps, s, np.minimum))
    bad_speed = np.flatnonzero(v > limit + REL_TOL * float(np.max(route.speed_limit_mps)))
    if bad_speed.size:
        k = bad_speed[0]
        return f"speed {v[k] * 3.6:.1f} km/h above the limit {limit[k] * 3.6:.1f} km/h at {s[k]:.0f} m"
    decel = (v[:-1] ** 2 - v[1:] ** 2) / (2 * grid.ds_m)
    hard = np.flatnonzero(decel > vehicle.decel_max_mps2 * (1 + REL_TOL))
    if hard.size:
        k = hard[0]
        return f"deceleration {decel[k]:.2f} m/s^2 above the limit {vehicle.decel_max_mps2:g} m/s^2 at {s[k]:.0f} m"
    # the limits at the exact node speeds, each excess in the unit and within the tolerance of
    # the verification's check of that limit (an excess within it is solver round-off)
    f_t = problem.layout.traction_n
    tol_n, tol_w = REL_TOL * vehicle.em_force_max_n, REL_TOL * rated_power_w(vehicle)
    hi0, hi1, _, _ = em_node_forces_n(vehicle, grid, v, f_t)  # the EM force at each end node
    torque = np.maximum(hi0, hi1) - vehicle.em_force_max_n
    power = np.maximum(hi0 * v[:-1], hi1 * v[1:]) - vehicle.em_power_max_w
    v_fast = np.maximum(v[:-1], v[1:])
    src_max = source_force_max_n(vehicle, grid, v)
    sources = (f_t - src_max) * v_fast / vehicle.em_efficiency  # the power balance's shortfall at the faster node
    over = (torque > tol_n) | (power > tol_w) | (sources > tol_w)
    if over.any():
        k = int(np.flatnonzero(over)[0])
        if torque[k] > tol_n or power[k] > tol_w:
            what, can = "EM torque" if torque[k] > tol_n else "EM power", em_force_bounds_n(vehicle, grid, v)[1][k]
        else:
            what, can = f"{vehicle.kind.sources_name} power", src_max[k]
        return (f"{what} limit: the profile demands {f_t[k] / 1e3:.2f} kN at the wheels at {s[k]:.0f} m, "
                f"the vehicle can give {can / 1e3:.2f} kN there")
    return ""


# A fixed-speed solve that stalls (InsufficientProgress, MaxIterations) short of Clarabel's
# 1e-8 is kept when its duality gap is below this fraction of the fuel (on a route that
# regenerates nearly all it needs the fuel term Clarabel sees is ~1e-6 of the total, and
# its relative gap cannot close) and the split passes the exact re-check.
STALLED_GAP_FRACTION = 1e-6


def drive_with_split(grid: Grid, vehicle: Vehicle, v_mps: np.ndarray, split) -> Evaluation | None:
    """The SCP's own power split at convergence, made exact without a second interior-point
    solve: where the exact battery loss at the true node speeds (the SCP priced it at the
    reference speed, within eps of the optimum) leaves the power balance short, the
    generator (or, without one, the battery) covers the difference; the powertrain's own
    sources (``split[4]``, when given) keep theirs. Kept only if the exact re-check passes;
    None otherwise (the caller then drives the profile afresh)."""
    start = time.perf_counter()
    v = np.asarray(v_mps, dtype=float)
    f_m, f_g, f_b, e0 = (np.array(a, dtype=float) if np.ndim(a) else float(a) for a in split[:4])
    own = dict(split[4]) if len(split) > 4 else {}
    dt = segment_times_s(grid, v)
    need = np.maximum(vehicle.em_efficiency * f_m, f_m / vehicle.em_efficiency) + vehicle.auxiliary_power_w * dt / grid.ds_m
    if own:  # what the powertrain's own sources feed the bus (the accounting's supply less F_G)
        need = need - stops.accounting(grid, vehicle).supply_n(np.zeros_like(f_m), own)
    c = vehicle.battery_resistance_ohm * np.maximum(v[:-1], v[1:]) / vehicle.battery_voltage_v**2
    if vehicle.has_generator:
        f_g = np.maximum(f_g, need + c * f_b**2 - f_b)
    else:  # the battery alone: the smaller root of c F_B^2 - F_B + need = 0
        disc = 1.0 - 4.0 * c * need
        if np.any(disc < 0):
            return None
        f_b = np.maximum(f_b, 2.0 * need / (1.0 + np.sqrt(disc)))
    f_m = tightened_em_force_n(grid, vehicle, v, f_m, f_g, f_b, own)  # what the generator over-covers: friction
    check = verify(grid, vehicle, v, f_m, f_g, f_b, e0, own)
    if not check.ok:
        return None
    return Evaluation(v_mps=v.copy(), drivable=True, reason="", f_m_n=f_m, f_g_n=f_g, f_b_n=f_b,
                      f_t_n=traction_force_n(vehicle, grid, v * v), battery_j=check.battery_j, own=own,
                      verification=check, solve_time_s=time.perf_counter() - start)


# Polish the SCP's own split into the fixed-speed optimum (``polish.py``) before a Clarabel
# solve. Off: from the SCP's split it was accepted on 5 of 15 re-drives measured and slower
# than the Clarabel re-drive on every one (bench/results/polish.json: random route 2, 0.95 s
# against 0.56 s); elsewhere the active set the split suggests is off by tens to hundreds of
# rows at the battery's bounds, the coasting kinks and the EM's limit, and the Newton steps
# of a wrong set run away (the built-in line, Braunschweig).
POLISH = False


def _polished(grid: Grid, vehicle: Vehicle, v: np.ndarray, split) -> tuple[Evaluation | None, str]:
    """The fixed-speed optimum polished from ``split`` (the SCP's), if it passes the polish's
    optimality check and the exact re-check; else None and why not."""
    start = time.perf_counter()
    problem = build_fixed_speed_problem(grid, vehicle, v, coasting=True)
    lay = problem.layout
    x0 = warm_point(problem, vehicle, *split[:4])
    out = polish(problem, x0, first_guess(problem, x0, tight_cones=True), cones_bind=True)
    if not out.ok:
        return None, out.reason
    own = lay.own_values(out.x)
    check = verify(grid, vehicle, v, *lay.forces_n(out.x), lay.battery_start_j(out.x), own)
    if not check.ok:
        return None, "the polished split failed the exact re-check"
    f_m, f_g, f_b = lay.forces_n(out.x)
    return Evaluation(v_mps=v, drivable=True, reason="", f_m_n=f_m, f_g_n=f_g, f_b_n=f_b, f_t_n=lay.traction_n,
                      battery_j=check.battery_j, own=own, verification=check,
                      solve_time_s=time.perf_counter() - start, polish="accepted"), ""


# The re-drive of a day whose chargers' common power is sized (one column of the fixed-speed
# problem in every charger's row): with Clarabel's equilibration 25-44 interior-point iterations
# against 43-64 without (examples/size_day.toml's day at battery scales 0.3-0.6 from one speed
# profile: 2.85 -> 1.39 s at 0.3, never more than one iteration worse), the same power to 1e-4
# kW and objective to 7e-7; elsewhere it costs iterations (the same day at a fixed power 48 ->
# 62, the built-in line 21 -> 23 at 10 m and 26 -> 28 at 2 m), so only there.
SIZED_CHARGER_SETTINGS = {"equilibrate_enable": True}


def _sized_charger(problem) -> bool:
    from ..assemble.chargers import StopChargers

    return any(isinstance(s, StopChargers) and s.sizing is not None for s in getattr(problem.layout, "sources", ()))


def evaluate_profile(grid: Grid, vehicle: Vehicle, v_mps: np.ndarray, fallback=None, polish_split: bool | None = None,
                     tighten: bool = True) -> Evaluation:
    """Drive node speeds ``v_mps`` exactly with the fuel-optimal power split.

    ``fallback = (f_m, f_g, f_b, battery_start_j[, own])`` (N, J; ``own`` the quantities of
    the powertrain's own sources): a split known for this profile (the SCP's own at
    convergence), kept if the fixed-speed solve fails and it passes the exact re-check; the
    evaluation's ``note`` then says so. ``polish_split`` (default ``POLISH``): first polish
    ``fallback`` into the optimum (``polish.py``); Clarabel solves only if that fails, and
    the evaluation's ``polish`` and ``note`` say why. ``tighten=False`` keeps Clarabel's split
    as it lands, slack loss cones included (what the tests and bench/cone_slack.py compare
    against; the exact re-check then refuses it where a cone is slack)."""
    start = time.perf_counter()
    v = np.asarray(v_mps, dtype=float).copy()
    if v.shape != (grid.n_nodes,):
        raise InputError(f"speed profile must have one value per node ({grid.n_nodes}), got shape {v.shape}")
    problem = build_fixed_speed_problem(grid, vehicle, v)
    lay = problem.layout
    reason = _local_reason(grid, vehicle, v, problem)
    if reason:
        return Evaluation(v_mps=v, drivable=False, reason=reason, solve_time_s=time.perf_counter() - start)
    polished = ""
    if (POLISH if polish_split is None else polish_split) and fallback is not None:
        done, why = _polished(grid, vehicle, v, fallback)
        if done is not None:
            done.solve_time_s = time.perf_counter() - start
            return done
        polished = f"fell back: {why}"
    sol = solve_once(problem, **(SIZED_CHARGER_SETTINGS if _sized_charger(problem) else {}))
    if sol.infeasible:
        return Evaluation(
            v_mps=v, drivable=False, solve_time_s=time.perf_counter() - start,
            reason=("no power split keeps the battery inside its energy window with equal start and end charge"
                    if vehicle.charge_sustaining else
                    f"no power split keeps the battery inside its energy window from its start charge "
                    f"{vehicle.battery_start_j / KWH_J:g} kWh to its end floor {vehicle.battery_end_min_j / KWH_J:g} kWh"),
        )
    note = ""
    split = None
    if sol.solved:
        split = (*lay.forces_n(sol.x), lay.battery_start_j(sol.x), lay.own_values(sol.x))
    elif np.all(np.isfinite(sol.x)) and sol.gap <= STALLED_GAP_FRACTION * abs(sol.objective):
        split = (*lay.forces_n(sol.x), lay.battery_start_j(sol.x), lay.own_values(sol.x))
        note = (f"fixed-speed power split: Clarabel stopped with {sol.status_name} at a duality gap of "
                f"{sol.gap * 1e3:.3g} J of fuel; kept because the split passed the exact re-check")
    if split is not None and tighten:  # a slack loss cone's phantom loss to the friction brake (tight_split.py)
        split = (tightened_em_force_n(grid, vehicle, v, *split[:3], split[4]), *split[1:])
    check = verify(grid, vehicle, v, *split) if split is not None else None
    if (check is None or not check.ok) and fallback is not None:
        repaired = drive_with_split(grid, vehicle, v, fallback)
        if repaired is not None:
            split = (repaired.f_m_n, repaired.f_g_n, repaired.f_b_n, float(repaired.battery_j[0]), repaired.own)
            check = repaired.verification
            note = (f"fixed-speed power split: Clarabel stopped with {sol.status_name}; the SCP's own power split "
                    f"at convergence, made exact, is kept (it passed the exact re-check)")
    if split is None:
        raise SolverError(f"fixed-speed power split: Clarabel stopped with status {sol.status_name}", sol.status_name)
    f_m, f_g, f_b, e0, own = split
    if polished:
        note = "; ".join(filter(None, [note, f"fixed-speed power split: the polish {polished}; Clarabel solved it"]))
    return Evaluation(
        v_mps=v, drivable=True, reason="", f_m_n=f_m, f_g_n=f_g, f_b_n=f_b, f_t_n=lay.traction_n,
        battery_j=check.battery_j, own=own, verification=check,
        solve_time_s=time.perf_counter() - start, clarabel_time_s=sol.solve_time_s,
        clarabel_setup_time_s=sol.setup_time_s, note=note, polish=polished,
    )
