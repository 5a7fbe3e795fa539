"""The peer: the same discrete problem written with a modelling layer (CVXPY + Clarabel).

Independent of ``assemble/``: written from docs/method.md (sections 3-4) with CVXPY atoms (the time
as ``inv_pos(sqrt(z_k) + sqrt(z_k+1))``, the battery loss as a square, the EM force at the
end nodes as the mean plus half the drag change plus the road force's deviation there from
its segment mean), in the same scaled units (kN, kJ). The
reference-speed dependent coefficients are constants, so every SCP iteration builds and
compiles the problem anew: CVXPY Parameters (DPP) would compile once, but its parameter
tensor for this problem needs tens of GiB already at ~2 000 nodes (measured: a 72 GiB
allocation at ds = 10 m on the built-in line). Test and benchmark dependency only; never
on the solving path.
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from socp.model.physics import distance_mean_speed, road_deviation_n, road_force_n

V_FLOOR = 1.0
WAIT_V_FLOOR = 0.1  # the floor of the waits' time tangents (assemble/problem.py: WAIT_V_FLOOR_MPS)


class PeerProblem:
    """``formulation="atoms"``: time as inv_pos(sqrt + sqrt), loss as a square, demand as a
    maximum, the way a CVXPY user writes it. ``formulation="cones"``: the project's own
    cones (w^2 <= z, dt (w_k + w_k+1) >= 2 ds, rotated loss cone) written as cp.SOC, so
    CVXPY hands Clarabel nearly the same conic problem and only the modelling layer differs.
    """

    def __init__(self, grid, vehicle, v_ref, formulation: str = "cones", common_power: bool = False,
                 tangent_waits=None):
        """``common_power``: every charger of the route has one power ``P`` (a variable, kW),
        minimised first (docs/method.md, section 10); ``tangent_waits`` (bool per stop): the
        waits whose driving time is bounded below by tangents (else the sum of dt)."""
        power = cp.Variable(nonneg=True, name="P") if common_power else None
        self._build(grid, vehicle, v_ref, formulation, common_power=power, tangent_waits=tangent_waits)
        veh, e, end, cons = vehicle, self.e, self.end, self.cons
        if veh.charge_sustaining:
            cons += [end == e[0]]
        else:
            cons += [e[0] == veh.battery_start_j / 1e3, end >= veh.battery_end_min_j / 1e3,
                     end >= veh.battery_energy_min_j / 1e3]
        objective = self.objective
        if not veh.charge_sustaining:
            used = e[0] - end  # kJ of battery energy, valued as fuel (plug-in) or itself (battery-electric)
            objective = objective + battery_value(veh) * used
        if power is not None:
            objective = objective + COMMON_POWER_WEIGHT * power
        self.power = power
        self.problem = cp.Problem(cp.Minimize(objective), cons)

    @classmethod
    def trip(cls, grid, vehicle, v_ref, formulation="cones", first_standing=True, last_standing=True,
             common_power=None):
        """One trip of a day: its rows and objective terms, without its end conditions
        (``PeerDay`` chains them); ``first_standing``/``last_standing`` False leave out what
        standing at its first/last stop costs (the terminal between two trips has it)."""
        out = cls.__new__(cls)
        out._build(grid, vehicle, v_ref, formulation, first_standing, last_standing, common_power)
        return out

    def _build(self, grid, vehicle, v_ref, formulation="cones", first_standing=True, last_standing=True,
               common_power=None, tangent_waits=None):
        veh = vehicle
        self.grid, self.vehicle = grid, veh
        n = grid.n_segments
        ds = grid.ds_m
        z = cp.Variable(n + 1, name="z")
        fm, fb = cp.Variable(n, name="fm"), cp.Variable(n, name="fb")
        # no generator on a battery-electric bus: its force is the constant 0
        fg = cp.Variable(n, name="fg") if veh.has_generator else cp.Constant(np.zeros(n))
        # battery energy on arrival at each node (kJ), written as its offset from the window's
        # middle: a 315 kWh pack's energies are ~1e6 kJ beside forces of ~1 kN, and that
        # spread alone left Clarabel "almost solved" (a fresh install, manhattan, 12 kW aux)
        e_mid = 0.5 * (veh.battery_energy_min_j + veh.battery_energy_max_j) / 1e3
        de = cp.Variable(n + 1, name="de")
        e = de + e_mid
        self.var = {"z": z, "fm": fm, "fg": fg, "fb": fb, "e": e}
        m_half = 0.5 * (veh.effective_mass_kg + grid.payload_kg) / 1e3
        drag = 0.5 * veh.air_density_kgm3 * veh.drag_coefficient * veh.frontal_area_m2 / 1e3
        road = road_force_n(veh, grid) / 1e3
        up0, up1, down0, down1 = (d / 1e3 for d in road_deviation_n(veh, grid))
        eta = veh.em_efficiency
        f_t = cp.multiply(m_half / ds, z[1:] - z[:-1]) + drag * 0.5 * (z[:-1] + z[1:]) + road
        half = 0.5 * drag * (z[1:] - z[:-1])
        # largest and smallest EM force at the start and end node of each segment
        f_hi, f_lo = (fm - half + up0, fm + half + up1), (fm - half + down0, fm + half + down1)
        vr = np.maximum(v_ref, V_FLOOR)
        v_fast = np.maximum(v_ref[:-1], v_ref[1:])
        loss = 1e3 * veh.battery_resistance_ohm * v_fast / veh.battery_voltage_v**2
        fuel_quad = veh.fuel_a2_per_w * 1e3 * ds * distance_mean_speed(v_ref)
        aux_kw = veh.auxiliary_power_w / 1e3  # drawn while driving: P_aux dt / ds per metre (kN)
        if formulation == "atoms":
            dt = 2 * cp.multiply(ds, cp.inv_pos(cp.sqrt(z[:-1]) + cp.sqrt(z[1:])))
            cons = [fg + fb >= cp.maximum(eta * fm, fm / eta) + cp.multiply(loss, cp.square(fb))
                    + cp.multiply(aux_kw / ds, dt), z >= 0]
        elif formulation == "cones":
            w, dt, y = cp.Variable(n + 1, name="w"), cp.Variable(n, name="dt"), cp.Variable(n, name="y")
            u = fg + fb - y - cp.multiply(aux_kw / ds, dt)
            wsum = w[:-1] + w[1:]
            cons = [
                w[grid.is_stop] == 0, y >= eta * fm, y >= fm / eta,
                cp.SOC(u + 1, cp.vstack([u - 1, 2 * cp.multiply(np.sqrt(loss), fb)]), axis=0),
                cp.SOC(z + 1, cp.vstack([z - 1, 2 * w]), axis=0),
                cp.SOC(dt + wsum, cp.vstack([dt - wsum, np.full(n, 0.0) + 2 * np.sqrt(2 * ds)]), axis=0),
            ]
        else:
            raise ValueError(f"unknown formulation {formulation!r}")
        cons += [
            z[grid.is_stop] == 0,
            fm >= f_t,
            e <= veh.battery_energy_max_j / 1e3, e >= veh.battery_energy_min_j / 1e3,
        ]
        for hi, lo in zip(f_hi, f_lo):
            cons += [hi <= veh.em_force_max_n / 1e3, lo >= veh.em_force_min_n / 1e3]
        moving = np.flatnonzero(~grid.is_stop)
        cons += [z[moving] <= grid.v_max_mps[moving] ** 2]
        vmin = moving[grid.v_min_mps[moving] > 0]
        if vmin.size:
            cons += [z[vmin] >= grid.v_min_mps[vmin] ** 2]
        if np.isfinite(veh.decel_max_mps2):
            cons += [z[:-1] - z[1:] <= 2 * veh.decel_max_mps2 * ds]
        # tangent limits F <= P/(2 v_r)(3 - z/v_r^2) = b - a z at both end nodes of each segment
        for off in (0, 1):
            seg = np.flatnonzero(~grid.is_stop[off:n + off])
            j = seg + off
            for force, power_w, sign in (
                (f_hi[off][seg], veh.em_power_max_w, 1), (f_lo[off][seg], -veh.em_power_min_w, -1),
                *(((fg[seg], veh.egu_power_max_w, 1),) if veh.has_generator else ()),
                (fb[seg], veh.battery_power_max_w, 1), (fb[seg], -veh.battery_power_min_w, -1),
            ):
                p = power_w / 1e3
                cons.append(sign * force <= 1.5 * p / vr[j] - cp.multiply(p / (2 * vr[j] ** 3), z[j]))
        # sum of dt per interval <= budget, as one sparse matrix (no per-interval masks)
        import scipy.sparse as sp

        member = sp.csr_matrix((np.ones(n), (grid.interval, np.arange(n))), shape=(grid.n_intervals, n))
        budgeted = np.flatnonzero(np.isfinite(grid.route.budget_s))  # the route's budgets; none: an arrive-by below
        cons.append(member[budgeted] @ dt <= grid.budget_s[budgeted])
        # arrive_by_s: leaving the first stop at 0, the bus reaches stop k after the segment
        # times before it and the dwells of the stops between
        by = grid.route.arrive_by_s
        for k in np.flatnonzero(np.isfinite(by)) if by is not None else []:
            cons.append(cp.sum(dt[:grid.stop_nodes[k]]) + float(np.sum(grid.dwell_s[1:k])) <= by[k])
        # traffic signals (docs/method.md, section 9): the bus leaves stop j at its timetable
        # time D_j and passes signal i at D_j + the segment times before it; the plan's
        # green window [a, b] bounds that on both sides (the earliest passing on dt)
        route = grid.route
        depart = np.cumsum(route.dwell_s) + np.concatenate([[0.0], np.cumsum(route.budget_s)])
        windows = route.signal_windows_s() if route.signals is not None else np.zeros((0, 2))
        for i in np.flatnonzero(np.isfinite(windows[:, 0])) if windows.size else []:
            node = int(np.argmin(np.abs(grid.positions_m - route.signals.position_m[i])))
            j = int(grid.interval[node - 1])
            passing = depart[j] + cp.sum(dt[grid.stop_nodes[j]:node])
            cons += [passing <= windows[i, 1], passing >= windows[i, 0]]
        # the battery: each stop's dwell drains P_B(aux) dwell (the battery alone at standstill);
        # at a halt at a red signal the bus stands for what its interval leaves of the budget
        # on a timetable (a recorded trip, a route with signals) the bus also stands at each
        # stop but the first for what the interval before leaves of its budget
        p_stand = veh.dwell_battery_power_w / 1e3
        n_stops = grid.stop_nodes.size
        waiting = np.arange(1, n_stops) if (route.timetable or route.signals is not None) else np.zeros(0, int)
        standing = grid.dwell_s.astype(float).copy()
        standing[waiting] += grid.budget_s[waiting - 1]
        if not first_standing or not last_standing:
            assert not waiting.size, "peer: a day of timetabled trips is not written here"
            standing[[*([0] if not first_standing else []), *([-1] if not last_standing else [])]] = 0.0
        drain = p_stand * standing  # per stop: the constant part, less the driving time below
        tangent = np.zeros(n_stops, bool) if tangent_waits is None else np.asarray(tangent_waits, bool)
        on_dt = waiting[~tangent[waiting]]
        if on_dt.size and p_stand:
            rows = np.concatenate([np.full(grid.stop_nodes[k] - grid.stop_nodes[k - 1], k) for k in on_dt])
            cols = np.concatenate([np.arange(grid.stop_nodes[k - 1], grid.stop_nodes[k]) for k in on_dt])
            drain = drain + sp.csr_matrix((np.full(rows.size, -p_stand), (rows, cols)), shape=(n_stops, n)) @ dt
        on_tangent = waiting[tangent[waiting]]
        if on_tangent.size and p_stand:
            # the driving time these waits count is bounded below (the dt bound it above): per
            # segment the tangent of 2 ds / (sqrt z_k + sqrt z_k+1) at the reference,
            # 3 ds / u_r - sum_j ds z_j / (u_r^2 v_r,j) over its moving nodes
            moving = (~grid.is_stop).astype(float)
            vw = np.maximum(v_ref, WAIT_V_FLOOR) * moving
            u_r = vw[:-1] + vw[1:]
            seg = np.flatnonzero((u_r > 0) & np.isin(grid.interval + 1, on_tangent))
            safe = np.where(vw > 0, vw, 1.0)
            t_low = (3 * ds[seg] / u_r[seg] - cp.multiply(ds[seg] * moving[seg] / (u_r[seg] ** 2 * safe[seg]), z[seg])
                     - cp.multiply(ds[seg] * moving[seg + 1] / (u_r[seg] ** 2 * safe[seg + 1]), z[seg + 1]))
            member = sp.csr_matrix((np.ones(seg.size), (grid.interval[seg] + 1, np.arange(seg.size))),
                                   shape=(n_stops, seg.size))
            drain = drain - p_stand * (member @ t_low)
        # a charger of the route (docs/method.md, section 10), where the battery takes grid
        # energy: it charges for the dwell less the connection time; standing drains first
        power_w = route.charger_w() if route.chargers is not None and not veh.charge_sustaining else np.zeros(n_stops)
        if not first_standing:
            power_w[0] = 0.0
        if not last_standing:
            power_w[-1] = 0.0
        t_c = np.where(power_w > 0, np.maximum(grid.dwell_s - veh.charge_delay_s, 0.0), 0.0)
        at = np.flatnonzero((power_w > 0) & (t_c > 0))
        self.cost, self.charges = 0, []
        plain = drain
        if at.size:
            gain, cost, rows_, grid_kj = charge(veh, power_w[at], t_c[at], common_power)
            cons += rows_
            self.cost, self.charges = cost, [grid_kj]
            pick = sp.csr_matrix((np.ones(at.size), (at, np.arange(at.size))), shape=(n_stops, at.size))
            drain = drain - pick @ (gain + p_stand * t_c[at])
        at_segment = sp.csr_matrix((np.ones(n_stops - 1), (grid.stop_nodes[:-1], np.arange(n_stops - 1))),
                                   shape=(n, n_stops - 1))
        drain_at = at_segment @ drain[:-1]
        cons += [e[1:] == e[:-1] - drain_at - cp.multiply(ds, fb)]
        cons += [e[grid.stop_nodes[:-1]] - drain[:-1] >= veh.battery_energy_min_j / 1e3]
        if at.size:  # the window after a charge, and before it (all the standing drained first)
            cons += [e[grid.stop_nodes[at]] - drain[at] <= veh.battery_energy_max_j / 1e3,
                     e[grid.stop_nodes[at]] - (plain[at] - p_stand * t_c[at]) >= veh.battery_energy_min_j / 1e3]
        end = e[-1] - drain[-1]  # after standing at the last stop
        objective = self.cost
        if veh.has_generator:
            cons += [fg >= 0]
            objective = objective + (veh.fuel_a0_w / 1e3 * cp.sum(dt) + veh.fuel_a1 * cp.sum(cp.multiply(ds, fg))
                                     + cp.sum(cp.multiply(fuel_quad, cp.square(fg))))
        self.cons, self.objective, self.e, self.end = cons, objective, e, end

    def solve(self, **settings):
        """Objective (kJ) and node speeds of the convex problem.

        An oracle must not turn red on a new release of a solver: when Clarabel stops short of
        "optimal" (its "almost solved" depends on release and platform), the problem is solved
        again with the settings of ``RETRIES`` in turn; the first optimal answer counts, and
        its constraint residuals are checked here, so no setting can pass off a wrong point.
        """
        statuses = []
        for retry in ({}, *RETRIES):
            try:
                self.problem.solve(solver=cp.CLARABEL, **{**settings, **retry})
                statuses.append(self.problem.status)
            except cp.SolverError as exc:
                statuses.append(f"error ({exc})")
            if statuses[-1] in (cp.OPTIMAL, cp.INFEASIBLE, cp.UNBOUNDED):  # a certain answer
                break
        if statuses[-1] != cp.OPTIMAL:
            raise RuntimeError(f"peer: CVXPY status {', then '.join(statuses)} (settings: the default, then RETRIES)")
        worst = max(float(np.max(c.violation(), initial=0.0)) for c in self.problem.constraints)
        if worst > RESIDUAL_MAX:
            raise RuntimeError(f"peer: 'optimal' but a constraint is violated by {worst:.1e} (> {RESIDUAL_MAX:g})")
        # problem.value re-evaluates sqrt(z), NaN when z sits at -1e-12: take the solver's value
        return self.problem.solution.opt_val, np.sqrt(np.maximum(self.var["z"].value, 0))


# The objective's charger terms (docs/method.md, section 10): a kJ of grid energy drawn at a
# charger is worth charger_efficiency kJ of battery energy, 0.1 % dearer; a common charger
# power costs 1e4 kJ per kW (it is minimised first).
CHARGE_PREMIUM = 1e-3
COMMON_POWER_WEIGHT = 1e4


def battery_value(veh) -> float:
    """What a kJ of battery energy used is worth in the objective (fuel-equivalent kJ on a
    plug-in hybrid, itself on a battery bus)."""
    if veh.has_generator:
        return (veh.electricity_price_eur_per_kwh / 3.6e6 / veh.charger_efficiency) / (
            veh.fuel_price_eur_per_l / veh.fuel_heating_value_j_per_l)
    return 1.0


def charge(veh, power_w, t_c, common_power=None):
    """Chargers of grid-side power ``power_w`` (W; or the variable ``common_power``, kW) over
    charging times ``t_c`` (s): grid energy G (kJ) within power x time, the auxiliary load fed
    first, the battery's chemical gain Q within its charging limit and less its loss
    R (Q / t_c / V)^2 t_c. Returns (Q, objective terms, constraints, G)."""
    m = t_c.size
    g, q = cp.Variable(m, name="G"), cp.Variable(m, name="Q")
    eta = veh.charger_efficiency
    k = 1e3 * veh.battery_resistance_ohm / (veh.battery_voltage_v**2 * t_c)  # loss kJ per kJ^2
    cap = power_w / 1e3 * t_c if common_power is None else common_power * t_c
    cons = [g >= 0, g <= cap, q <= -veh.battery_power_min_w / 1e3 * t_c,
            cp.square(cp.multiply(np.sqrt(k), q)) <= eta * g - veh.auxiliary_power_w / 1e3 * t_c - q]
    cost = battery_value(veh) * eta * (1 + CHARGE_PREMIUM) * cp.sum(g)
    return q, cost, cons, g


class PeerDay:
    """A day of trips (``model/day.py``'s ``Day``), each trip a problem of its own, chained by
    the battery alone: the terminal between two trips stands for the trip's last dwell, the
    layover and the next trip's first dwell, with the layover's charger there (else a
    route's own), and the battery leaving it is the next trip's start. Written from
    docs/method.md, not from the joined route of ``model/day.py``. ``v_refs``: one reference
    per trip (on ``make_grid(trip.route, ds)``)."""

    def __init__(self, day, vehicle, ds, v_refs, formulation="cones", common_power: bool = False,
                 charger_w: float | None = None):
        from socp.model import make_grid

        veh = vehicle
        power = cp.Variable(nonneg=True, name="P") if common_power else None
        n = day.n_trips
        self.trips = []
        for i, (trip, v) in enumerate(zip(day.trips, v_refs)):
            route = trip.route
            if charger_w is not None and route.chargers is not None:  # every charger at that power
                route = route.__class__(**{**route.__dict__, "chargers": route.chargers.with_power(charger_w)})
            self.trips.append(PeerProblem.trip(make_grid(route, ds), veh, np.asarray(v, float), formulation,
                                               first_standing=i == 0, last_standing=i == n - 1, common_power=power))
        cons = [c for t in self.trips for c in t.cons]
        objective = sum(t.objective for t in self.trips)
        p_stand = veh.dwell_battery_power_w / 1e3
        e_min, e_max = veh.battery_energy_min_j / 1e3, veh.battery_energy_max_j / 1e3
        self.layover_grid = []
        for i in range(n - 1):
            here, there = day.trips[i], day.trips[i + 1]
            standing = here.route.dwell_s[-1] + here.layover_s + there.route.dwell_s[0]
            watts = here.charger_w or max(here.route.charger_w()[-1], there.route.charger_w()[0])
            if charger_w is not None and watts > 0:
                watts = charger_w
            t_c = standing - veh.charge_delay_s
            arrive = self.trips[i].end
            leave = arrive - p_stand * standing
            if watts > 0 and t_c > 0 and not veh.charge_sustaining:
                q, cost, rows_, g = charge(veh, np.array([watts]), np.array([t_c]), power)
                cons += rows_
                objective = objective + cost
                leave = leave + q[0] + p_stand * t_c
                cons += [arrive - p_stand * (standing - t_c) >= e_min, leave <= e_max]
                self.layover_grid.append(g)
            cons += [leave >= e_min, self.trips[i + 1].e[0] == leave]
        first, end = self.trips[0].e[0], self.trips[-1].end
        if veh.charge_sustaining:  # over the day, not per trip
            cons += [end == first]
        else:
            cons += [first == veh.battery_start_j / 1e3, end >= veh.battery_end_min_j / 1e3, end >= e_min]
            objective = objective + battery_value(veh) * (first - end)
        if power is not None:
            objective = objective + COMMON_POWER_WEIGHT * power
        self.power, self.end = power, end
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        self.var = {"z": cp.hstack([t.var["z"] for t in self.trips])}

    def solve(self, **settings):
        """Objective (kJ) and each trip's node speeds."""
        obj, _ = PeerProblem.solve(self, **settings)
        return obj, [np.sqrt(np.maximum(t.var["z"].value, 0)) for t in self.trips]


def day_scp(day, vehicle, ds, v_refs, eps=1e-3, max_iterations=20, **kwargs):
    """The SCP loop over a day through CVXPY (eq. (25) over the whole day); returns
    (objective kJ, speeds per trip, iterations, the last problem)."""
    from socp.model import make_grid

    grids = [make_grid(t.route, ds) for t in day.trips]
    length = sum(g.length_m for g in grids)
    for it in range(1, max_iterations + 1):
        peer = PeerDay(day, vehicle, ds, v_refs, **kwargs)
        obj, vs = peer.solve()
        delta = sum(float(np.sum(np.abs(v - r) * g.node_weights_m)) for v, r, g in zip(vs, v_refs, grids)) / length
        v_refs = vs
        if delta <= eps:
            break
    return obj, v_refs, it, peer


# What the peer retries with when Clarabel ends short of optimal: a direct solve with deeper
# iterative refinement, then more static regularisation (each solved the one problem on
# which a fresh install of 2026-12 ended "almost solved" before the battery energy was
# centred). Residual bound of an accepted point, in the problem's units (kN, kJ, s, m^2/s^2):
# Clarabel's default feasibility tolerance is 1e-8 relative to values of at most ~1e4.
RETRIES = (
    {"direct_solve_method": "qdldl", "iterative_refinement_reltol": 1e-14,
     "iterative_refinement_abstol": 1e-14, "iterative_refinement_max_iter": 30},
    {"static_regularization_constant": 1e-7, "max_iter": 400},
)
RESIDUAL_MAX = 1e-4


def solve(grid, vehicle, v_ref, formulation="cones", tangent_waits=None):
    """Objective (kJ) and node speeds of the convex problem linearised at ``v_ref``."""
    return PeerProblem(grid, vehicle, v_ref, formulation, tangent_waits=tangent_waits).solve()


def scp(grid, vehicle, v_ref, eps=1e-3, max_iterations=20, formulation="cones", **settings):
    """The SCP loop through CVXPY; returns (objective kJ, v, iterations, seconds)."""
    start = time.perf_counter()
    w = np.zeros(grid.n_nodes)
    w[:-1] += 0.5 * grid.ds_m
    w[1:] += 0.5 * grid.ds_m
    for it in range(1, max_iterations + 1):
        obj, v = PeerProblem(grid, vehicle, v_ref, formulation).solve(**settings)
        delta = np.sum(np.abs(v - v_ref) * w) / grid.length_m
        v_ref = v
        if delta <= eps:
            break
    return obj, v, it, time.perf_counter() - start
