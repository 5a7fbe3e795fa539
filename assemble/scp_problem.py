"""The convexified problem of one SCP iteration (docs/method.md, sections 3-4), assembled directly.

Variables (scaled units of ``problem.py``), in this column order:
``z`` kinetic-energy state v^2 at every node that is not a stop (z = 0 at stops is
eliminated), ``w <= sqrt(z)`` at the same nodes, ``E`` battery energy at nodes 0..N-1,
then per segment ``F_M, y``, the powertrain's sources (``powertrains/``: the generator's
``F_G``), ``dt``. The battery force is eliminated by the battery dynamics,
``F_B,k = (E_k - E_k+1) / ds`` (E cyclic: node N is node 0), except where a stop drains
the battery (``layout.py``).

Rows: nonnegative cone (force balance with brakes
F_M >= F_t, electric demand, EM torque limits, tangent power limits at both end nodes of
every segment, F_G >= 0, battery window, deceleration limit, speed limits, schedule, arrive-by times), then second-order cones
(battery loss; ``w^2 <= z``; ``dt (w_k + w_k+1) >= 2 ds``). On a timetable, per waiting
stop a zero-cone row defines the driving time its wait counts (``wait_rows``).

Tangent power limits (valid for any reference, conservative): for a limit P on a force,
F <= P / v ~ P/(2 v_r) (3 - z / v_r^2), i.e. ``F + P/(2 v_r^3) z <= 3P / (2 v_r)``.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import drag_coefficient_n_per_m2s2, effective_mass_kg, road_deviation_n, road_force_n
from ..model.units import KJ, KN

from . import kernels, powertrains
from .csc import Triplets
from .energy_offset import offset_battery_energy
from .layout import ScpLayout
from .power_split import (
    add_battery_force, battery_rows, battery_window_rows, demand_rows, loss_coefficient, loss_cone_rows, start_charge_row,
)
from .problem import V_FLOOR_MPS, WAIT_V_FLOOR_MPS, ConicProblem, TimeTangentSpec, UpdateSpec, diagonal_p
from .stops import StopEnergy, stop_energy


def build_scp_problem(grid: Grid, vehicle: Vehicle, v_ref: np.ndarray, use_numba: bool = True,
                      elastic: bool = False, battery_floor: bool = True, tangent_waits=None,
                      like: ConicProblem | None = None) -> ConicProblem:
    """Assemble the convex problem linearised at node speeds ``v_ref`` (m/s, shape (N+1,)).

    ``elastic``: each interval may take ``extra_s >= 0`` more than its budget, at a cost that
    dominates the fuel; the solution then says how much time each interval lacks.
    ``battery_floor=False`` leaves out the battery's lower bounds (for the diagnosis of a
    pack that cannot complete the route; ``"elastic"``: every lower bound may fall by one
    column ``floor_slack``, which the objective makes small, chargers counted).
    ``tangent_waits`` (bool per stop, None: none): the waits whose driving time is a lower
    bound by tangents (``wait_rows``) instead of the sum of dt (the SCP's choice where it
    found the time cones slack before a wait, ``core/scp.py``).
    ``like``: a problem assembled before on this grid (a sizing loop's last vehicle): where
    the new one has its pattern, its CSC order and re-linearised positions are reused
    (checked entry by entry; the values are the new vehicle's either way)."""
    sources = powertrains.of(vehicle)  # the powertrain's block: its battery end and sources
    energy = stop_energy(grid, vehicle, sources.sources)  # what standing at the stops costs, the waits on dt
    lay = ScpLayout.of(grid.is_stop, grid.ds_m, grid.n_intervals, energy, sources, elastic,
                       floor_slack=battery_floor == "elastic",  # a diagnosis: how far the floor must fall
                       tangent_waits=tangent_waits)
    n_seg = grid.n_segments
    k = np.arange(n_seg)
    zc, wc = lay.z_of_node, lay.w_of_node
    t = Triplets(lay.n)
    rows = lay.blocks
    ctx = powertrains.Context(t, vehicle, grid, lay)
    energy.bind(ctx)

    def block(name, first, count):
        rows[name] = slice(first, first + count)

    # -- zero cone: the battery dynamics where F_B is a column (a dwell drain), the start charge
    if np.any(lay.FB >= 0):
        block("battery", t.n_rows, int(np.sum(lay.FB >= 0)))
    battery_rows(t, grid, lay, energy)
    start_charge_row(t, vehicle, lay)
    first = t.n_rows
    wait_entries = wait_rows(t, grid, lay)
    block("wait_time", first, t.n_rows - first)
    sources_rows(ctx, "zero_rows", "sources_zero")
    n_zero = t.n_rows

    # -- nonnegative cone
    block("force_balance", t.n_rows, n_seg)
    m_half = 0.5 * effective_mass_kg(vehicle, grid) / KN
    drag = drag_coefficient_n_per_m2s2(vehicle) / KN
    r = t.rows(-road_force_n(vehicle, grid) / KN) + k
    t.add(r, zc[k], -m_half / grid.ds_m + 0.5 * drag)
    t.add(r, zc[k + 1], m_half / grid.ds_m + 0.5 * drag)
    t.add(r, lay.FM, -1.0)

    first = t.n_rows
    demand_rows(t, vehicle, grid, lay)  # y >= eta F_M, y >= F_M / eta, F_G >= 0
    block("demand", first, t.n_rows - first)
    first = t.n_rows
    battery_window_rows(t, vehicle, grid, lay, energy, floor=battery_floor)
    block("battery_window", first, t.n_rows - first)
    sources_rows(ctx, "store_rows", "sources_store")
    # The EM force varies on a segment with the demanded force (F_M is its mean): at end
    # node j it is F_M + D (z_j - z_other) / 2 plus the road force there less its segment
    # mean (model.physics.em_node_forces_n; widened to a grade breakpoint inside the
    # segment). EM limits hold for that node force at both nodes.
    seg = np.concatenate([k, k])
    node = np.concatenate([k, k + 1])
    other = np.concatenate([k + 1, k])
    up0, up1, down0, down1 = road_deviation_n(vehicle, grid)
    road_dev = {1.0: np.concatenate([up0, up1]) / KN, -1.0: -np.concatenate([down0, down1]) / KN}  # sign * deviation
    block("em_torque", t.n_rows, 2 * seg.size)
    for sign, limit in ((1.0, vehicle.em_force_max_n), (-1.0, -vehicle.em_force_min_n)):
        r = t.rows(limit / KN - road_dev[sign]) + np.arange(seg.size)
        t.add(r, lay.FM[seg], sign)
        t.add(r, zc[node], sign * 0.5 * drag)
        t.add(r, zc[other], -sign * 0.5 * drag)

    # tangent power limits at each moving end node of each segment
    moving = zc[node] >= 0
    seg, node, other = seg[moving], node[moving], other[moving]
    road_dev = {sign: dev[moving] for sign, dev in road_dev.items()}
    limits = [  # (force columns per segment, None: the battery's; sign, |P| in W, node-force correction)
        (lay.FM, 1.0, vehicle.em_power_max_w, True),
        (lay.FM, -1.0, -vehicle.em_power_min_w, True),
        *((cols, sign, p, False) for s in lay.sources for cols, sign, p in s.limits(vehicle, lay.own)),
        (None, 1.0, vehicle.battery_power_max_w, False),
        (None, -1.0, -vehicle.battery_power_min_w, False),
    ]
    t_node, t_power, t_offset, t_entry, t_row, t_rhs = [], [], [], [], [], []
    block("power_limits", t.n_rows, len(limits) * seg.size)
    for cols, sign, power_w, node_force in limits:
        r = t.rows(np.zeros(seg.size)) + np.arange(seg.size)
        if cols is None:
            add_battery_force(t, r, seg, sign, grid, lay)
        else:
            t.add(r, cols[seg], sign)
        offset = sign * 0.5 * drag if node_force else 0.0
        t_entry.append(t.add(r, zc[node], 0.0))
        if node_force:
            t.add(r, zc[other], -offset)
        t_node.append(node)
        t_power.append(np.full(seg.size, power_w / 1e3) if np.ndim(power_w) == 0 else np.asarray(power_w)[seg] / 1e3)
        t_offset.append(np.full(seg.size, offset))
        t_rhs.append(-road_dev[sign] if node_force else np.zeros(seg.size))
        t_row.append(r)

    block("deceleration", t.n_rows, 0)
    if np.isfinite(vehicle.decel_max_mps2):  # z_k - z_k+1 <= 2 a ds
        r = t.rows(2 * vehicle.decel_max_mps2 * grid.ds_m) + k
        t.add(r, zc[k], 1.0)
        t.add(r, zc[k + 1], -1.0)
        block("deceleration", r[0], n_seg)
    free = lay.free_nodes
    block("speed_max", t.n_rows, free.size)
    r = t.rows(grid.v_max_mps[free] ** 2) + np.arange(free.size)
    t.add(r, lay.z, 1.0)
    vmin_nodes = free[grid.v_min_mps[free] > 0]
    block("speed_min", t.n_rows, vmin_nodes.size)
    r = t.rows(-grid.v_min_mps[vmin_nodes] ** 2) + np.arange(vmin_nodes.size)
    t.add(r, zc[vmin_nodes], -1.0)
    block("schedule", t.n_rows, grid.n_intervals)
    r = t.rows(grid.budget_s)
    t.add(r + grid.interval, lay.dt, 1.0)
    if elastic:
        j = np.arange(grid.n_intervals)
        t.add(r + j, lay.extra_s, -1.0)
        r = t.rows(np.zeros(grid.n_intervals))
        t.add(r + j, lay.extra_s, -1.0)
    first = t.n_rows
    arrive_by_rows(t, grid, lay, elastic)
    block("arrive_by", first, t.n_rows - first)
    first = t.n_rows
    signal_entries = signal_rows(t, grid, lay)
    block("signals", first, t.n_rows - first)
    n_nonneg = t.n_rows - n_zero

    # -- second-order cones
    block("loss_cone", t.n_rows, 3 * n_seg)
    aux = vehicle.auxiliary_power_w / 1e3 / grid.ds_m if vehicle.auxiliary_power_w else None  # kN per s of dt
    l_entry, l_seg, l_scale = loss_cone_rows(t, grid, lay, np.zeros(n_seg), aux_per_dt=aux)
    block("speed_cone", t.n_rows, 3 * free.size)
    r = t.rows(np.tile([1.0, -1.0, 0.0], free.size)) + 3 * np.arange(free.size)
    t.add(r, lay.z, -1.0)
    t.add(r + 1, lay.z, -1.0)
    t.add(r + 2, lay.w, -2.0)
    block("time_cone", t.n_rows, 3 * n_seg)
    b_time = np.zeros((n_seg, 3))
    b_time[:, 2] = 2.0 * np.sqrt(2.0 * grid.ds_m)
    r = t.rows(b_time.ravel()) + 3 * k
    t.add(r, lay.dt, -1.0)
    t.add(r + 1, lay.dt, -1.0)
    for nodes in (k, k + 1):
        t.add(r, wc[nodes], -1.0)
        t.add(r + 1, wc[nodes], 1.0)
    sources_rows(ctx, "cone_rows", "sources_cone")
    n_soc = (t.n_rows - n_zero - n_nonneg) // 3

    A, b, position = t.build(None if like is None or like.entry_position is None else (like.A, like.entry_position))
    q, P, f_pos, f_seg, f_coef, constant, prox_pos = objective(ctx, energy)
    if elastic:  # a second of lateness costs more than any fuel or energy
        q[lay.extra_s] = 1e3 * max(vehicle.fuel_a0_w / 1e3, 1.0)
    if lay.floor_slack is not None:  # a kJ below the floor costs more than any energy, less than lateness
        q[lay.floor_slack] = 10.0

    spec = UpdateSpec(
        v_floor=V_FLOOR_MPS,
        t_node=np.concatenate(t_node).astype(np.int64),
        t_power=np.concatenate(t_power),
        t_offset=np.concatenate(t_offset),
        t_rhs=np.concatenate(t_rhs),
        t_pos_a=position[np.concatenate(t_entry)],
        t_pos_b=np.concatenate(t_row).astype(np.int64),
        l_seg=l_seg.astype(np.int64),  # F_B eliminated: two entries (E_k, E_next), else its column
        l_coef=np.full(l_seg.size, loss_coefficient(vehicle)),
        l_scale=l_scale,
        l_pos=position[l_entry],
        f_seg=f_seg,
        f_coef=f_coef,
        f_pos=f_pos,
        prox_pos=prox_pos,
        prox_col=lay.z,
        prox_weight=grid.node_weights_m[lay.free_nodes] / grid.length_m,
    )
    for name, entries in (("signal", signal_entries), ("wait", wait_entries)):
        if entries is not None:
            entries.pos_a = position[entries.pos_a]
            setattr(spec, name, entries)
    lay.m = A.shape[0]
    problem = ConicProblem(P=P, q=q, A=A, b=b, n_zero=n_zero, n_nonneg=n_nonneg, n_soc=n_soc,
                           layout=lay, constant_kj=constant, update=spec, screenable=lay.screenable(),
                           entry_position=position)
    if like is not None and like.update is not None:
        spec.share_positions(like.update)
    offset_battery_energy(problem, vehicle)  # E - E_ref, window rows scaled: units independent of the pack
    relinearise(problem, v_ref, use_numba=use_numba)
    return problem


def arrive_by_rows(t: Triplets, grid: Grid, lay, elastic: bool = False) -> None:
    """Nonnegative cone: the bus arrives at each stop k with an ``arrive_by_s`` in time,
    ``sum of dt over every segment before stop k <= drive_by_s[k]`` (the arrive-by less the
    dwells of the stops between, ``Grid.drive_by_s``); dt bounds the true time from above,
    so the row is exact. Elastic: the extra time of the intervals before k counts too."""
    if grid.drive_by_s is None:
        return
    stops = np.flatnonzero(np.isfinite(grid.drive_by_s))
    if not stops.size:
        return
    ends = grid.stop_nodes[stops]  # the segments before stop k: 0 .. ends[q] - 1
    r = t.rows(grid.drive_by_s[stops])
    row = np.repeat(np.arange(stops.size), ends)
    seg = np.arange(int(ends.sum())) - np.repeat(np.cumsum(ends) - ends, ends)
    t.add(r + row, lay.dt[seg], 1.0)
    if elastic:
        row = np.repeat(np.arange(stops.size), stops)  # stop k follows intervals 0 .. k-1
        j = np.arange(int(stops.sum())) - np.repeat(np.cumsum(stops) - stops, stops)
        t.add(r + row, lay.extra_s[j], -1.0)


def signal_rows(t: Triplets, grid: Grid, lay) -> TimeTangentSpec | None:
    """Nonnegative cone: pass each signal in its planned green window [a, b]. The moment
    the bus passes is its timetable departure D from the stop before plus the segment times
    to the signal: ``sum dt <= b - D`` is exact (dt bounds the true time from above). The
    earliest passing, ``true time >= a - D``, is not convex: ``sum dt >= a - D`` holds it
    where dt is the true time (the time cone is tight, as where time costs idle fuel or
    auxiliary energy), which the verification checks; where the plan asks for it
    (``SignalPlan.tangent``), the row is written with tangents instead, valid at any
    reference and exact at it (``problem.TimeTangentSpec``; the SCP then converges more slowly).
    Returns the spec of the tangent rows (entry numbers in ``pos_a``)."""
    route = grid.route
    windows = route.signal_windows_s()
    passing = np.flatnonzero(np.isfinite(windows[:, 0])) if windows.size else np.zeros(0, dtype=np.int64)
    if not passing.size:
        return None
    depart = route.timetable_departures_s()
    n = grid.signal_nodes[passing]
    j = grid.interval[n - 1]
    first_seg = grid.stop_nodes[j]
    d = depart[j]
    a, b = windows[passing, 0], windows[passing, 1]
    r = t.rows(b - d)
    for i in range(passing.size):
        t.add(r + i, lay.dt[first_seg[i]:n[i]], 1.0)
    early = np.flatnonzero(a > d)
    plan = route.signal_plan
    tangent = np.array([bool(plan.tangent[i]) for i in passing[early]], dtype=bool)
    linear = early[~tangent]  # sum dt >= a - D: exact where dt is the true time (module docstring)
    r = t.rows(-(a[linear] - d[linear]))
    for q, i in enumerate(linear):
        t.add(r + q, lay.dt[first_seg[i]:n[i]], -1.0)
    early = early[tangent]
    if not early.size:
        return None
    r = t.rows(np.zeros(early.size))
    return time_tangent_rows(t, grid, lay, r + np.arange(early.size), -(a[early] - d[early]),
                             [(first_seg[i], n[i]) for i in early], V_FLOOR_MPS)


def wait_rows(t: Triplets, grid: Grid, lay) -> TimeTangentSpec | None:
    """Zero cone: each tangent wait's column ``tau`` (``layout.ScpLayout.wait_s``) is the
    driving time of the interval before it bounded below by tangents at the reference
    (``problem.TimeTangentSpec``), so the wait ``T - tau`` the battery pays for is at least
    the true one, and exact at the reference. The dt columns bound the true time from above
    (the time cone, tight only where time costs): written with them, the wait lets a slack
    cone shorten it on paper where the battery binds during it (a series hybrid whose last
    wait drains its whole window ended 13.5 kJ short in the exact re-check). The tangents
    cost the SCP speed (they lack the time's curvature, a proximal pull), so the SCP uses
    them only where it finds the cones slack."""
    stops = np.flatnonzero(lay.wait_s >= 0)
    if not stops.size:
        return None
    r = t.rows(np.zeros(stops.size)) + np.arange(stops.size)
    t.add(r, lay.wait_s[stops], 1.0)
    return time_tangent_rows(t, grid, lay, r, np.zeros(stops.size),
                             [(grid.stop_nodes[j - 1], grid.stop_nodes[j]) for j in stops], WAIT_V_FLOOR_MPS)


def time_tangent_rows(t: Triplets, grid: Grid, lay, rows: np.ndarray, rhs: np.ndarray, spans, v_floor: float
                      ) -> TimeTangentSpec:
    """The z entries (values set by ``relinearise``) of ``rows``, each holding the time of the
    segments ``first .. end - 1`` of its span ``(first, end)`` bounded below by tangents, and
    their spec. A segment with no moving node adds nothing (0 bounds its time below)."""
    moving = (~grid.is_stop).astype(float)
    pair_row, pair_seg, pair_entry, entry_node, ids = [], [], [], [], []
    count = 0
    for q, (first, end) in enumerate(spans):
        nodes = np.arange(first, end + 1)
        nodes = nodes[moving[nodes] > 0]
        entry = np.full(grid.n_nodes, -1, dtype=np.int64)
        entry[nodes] = count + np.arange(nodes.size)
        ids.append(t.add(np.full(nodes.size, rows[q]), lay.z_of_node[nodes], 0.0))
        entry_node.append(nodes)
        count += nodes.size
        seg = np.arange(first, end)
        seg = seg[(moving[seg] + moving[seg + 1]) > 0]
        pair_row.append(np.full(seg.size, q))
        pair_seg.append(seg)
        pair_entry.append(np.stack([entry[seg], entry[seg + 1]], axis=1))
    pair_seg = np.concatenate(pair_seg).astype(np.int64)
    return TimeTangentSpec(row=np.asarray(rows, dtype=np.int64), rhs=np.asarray(rhs, dtype=float),
                           pair_row=np.concatenate(pair_row).astype(np.int64), pair_seg=pair_seg,
                           pair_ds=grid.ds_m[pair_seg], pair_entry=np.concatenate(pair_entry).astype(np.int64),
                           entry_node=np.concatenate(entry_node).astype(np.int64), pos_a=np.concatenate(ids),
                           moving=moving, v_floor=v_floor)


def sources_rows(ctx: powertrains.Context, method: str, family: str) -> None:
    """The rows ``method`` of every source of the powertrain, as the row family ``family``
    (recorded only when there are some)."""
    first = ctx.t.n_rows
    for source in ctx.lay.sources:
        getattr(source, method)(ctx, ctx.lay.own)
    if ctx.t.n_rows > first:
        ctx.lay.blocks[family] = slice(first, ctx.t.n_rows)


def objective_terms(ctx: powertrains.Context, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The sources' objective terms (``powertrains.Source.objective``): linear ones added to
    ``q``; their speed-dependent diagonal (columns, coefficient per unit vbar, one per
    segment) and constant returned."""
    cols, coef, constant = [np.zeros(0, dtype=np.int64)], [np.zeros(0)], 0.0
    for source in ctx.lay.sources:
        c, a, k = source.objective(ctx, ctx.lay.own, q)
        cols.append(np.asarray(c, dtype=np.int64))
        coef.append(np.asarray(a, dtype=float))
        constant += k
    return np.concatenate(cols), np.concatenate(coef), constant


def objective(ctx: powertrains.Context, energy: StopEnergy):
    """The objective in kJ: the sources' terms (the generator's fuel a0 dt + a1 ds F_G +
    a2 ds vbar F_G^2, ``P`` holding the last term's coefficients per unit vbar: f_seg, f_coef
    at P.data[f_pos]) plus the battery energy used, valued by the powertrain's
    ``battery_value`` (not charge-sustaining: E_0 - E_N + the drain while standing at the
    last stop, whose constant part is ``constant`` and, on a timetable, whose driving-time
    part is on the last interval's dt)."""
    vehicle, grid, lay = ctx.vehicle, ctx.grid, ctx.lay
    q = np.zeros(lay.n)
    quad_cols, quad, constant = objective_terms(ctx, q)
    # P: the sources' quadratics, and a zero on every z's diagonal (the proximal term's
    # place, ``problem.UpdateSpec.prox_*``)
    P, pos = diagonal_p(lay.n, np.concatenate([quad_cols, lay.z]), np.zeros(quad_cols.size + lay.z.size))
    f_pos, prox_pos = pos[:quad_cols.size], pos[quad_cols.size:]
    f_seg = np.tile(np.arange(grid.n_segments, dtype=np.int64), quad_cols.size // max(grid.n_segments, 1))
    w = lay.powertrain.battery_value(vehicle)
    if w:
        q[lay.E[-1]] -= w
        constant += w * (vehicle.battery_start_j / KJ + energy.per_stop_kj[-1])
        energy.add_to_objective(q, lay, grid.stop_nodes.size - 1, w)  # a wait there: P (T - sum dt)
    return q, P, f_pos, f_seg, quad, constant, prox_pos


def relinearise(problem: ConicProblem, v_ref: np.ndarray, use_numba: bool = True) -> None:
    """Rewrite, in place, every value of ``problem`` that depends on the reference speed."""
    v_ref = np.asarray(v_ref, dtype=float)
    spec = problem.update
    update = kernels.update_numba if use_numba else kernels.update_numpy
    update(spec, v_ref, problem.A.data, problem.b, problem.P.data)
    if spec.prox_rho:
        rho_w = spec.prox_rho * spec.prox_weight
        problem.P.data[spec.prox_pos] = rho_w
        problem.q[spec.prox_col] = -rho_w * v_ref[problem.layout.free_nodes] ** 2


def proximal_constant_kj(problem: ConicProblem, v_ref: np.ndarray) -> float:
    """What the proximal term leaves out of the solver's objective: rho/2 sum w z_r^2 (the
    objective with it is the model's plus rho/2 sum w (z - z_r)^2)."""
    spec = problem.update
    if not spec.prox_rho:
        return 0.0
    z_r = np.asarray(v_ref, float)[problem.layout.free_nodes] ** 2
    return 0.5 * spec.prox_rho * float(np.sum(spec.prox_weight * z_r**2))
