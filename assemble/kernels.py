"""Re-linearisation kernels: new values of the reference-speed dependent entries.

Each kernel is a flat loop over preallocated arrays (numba), with a NumPy twin that the
tests compare against. Inputs: ``v_ref`` node speeds (m/s, >= 0); index arrays are int64.
Outputs are written in place into ``a_data`` (``A.data``), ``b`` and ``p_data`` (``P.data``).

- tangent rows  ``+-F + (P/(2 v^3) + offset) z_j <= 3 P / (2 v) + rhs``, ``v = max(v_ref[j], v_floor)``
- loss cone     entry ``-2 sqrt(c v)`` on ``F_B`` (times ``l_scale``: F_B is a difference of E),
                ``v`` the faster node of the segment
- fuel          ``P`` diagonal ``2 a2 ds vbar``, ``vbar`` the distance-mean segment speed
- time tangents driving time bounded below by tangents (``problem.TimeTangentSpec``: the
                signals' earliest passing, the waits' driving time): entries ``sum ds / (u_r^2 v)``
                on z, right-hand side ``sum 3 ds / u_r`` plus the row's constant (``-(a - D)``)
"""

from __future__ import annotations

import math

import numpy as np

from .jit import cached_njit

_jit = cached_njit(nogil=True, error_model="numpy")  # its cache loaded without numba's set-up (jit.py)


@_jit
def _update_kernel(v_ref, v_floor, t_node, t_power, t_offset, t_rhs, t_pos_a, t_pos_b, l_seg, l_coef, l_scale, l_pos,
                   f_seg, f_coef, f_pos, a_data, b, p_data):
    for i in range(t_node.size):
        v = max(v_ref[t_node[i]], v_floor)
        a_data[t_pos_a[i]] = t_power[i] / (2.0 * v * v * v) + t_offset[i]
        b[t_pos_b[i]] = 1.5 * t_power[i] / v + t_rhs[i]
    for i in range(l_seg.size):
        k = l_seg[i]
        v = max(v_ref[k], v_ref[k + 1])
        a_data[l_pos[i]] = -2.0 * l_scale[i] * math.sqrt(l_coef[i] * v)
    for i in range(f_seg.size):
        k = f_seg[i]
        v0 = v_ref[k]
        v1 = v_ref[k + 1]
        tot = v0 + v1
        vbar = 0.0
        if tot > 0.0:
            vbar = (2.0 / 3.0) * (v0 * v0 + v0 * v1 + v1 * v1) / tot
        p_data[f_pos[i]] = f_coef[i] * vbar


@_jit
def _signal_kernel(v_ref, v_floor, row, rhs, pair_row, pair_seg, pair_ds, pair_entry, entry_node, pos_a, moving,
                   a_data, b):
    for e in range(pos_a.size):
        a_data[pos_a[e]] = 0.0
    for r in range(row.size):
        b[row[r]] = rhs[r]
    for p in range(pair_seg.size):
        k = pair_seg[p]
        u = moving[k] * max(v_ref[k], v_floor) + moving[k + 1] * max(v_ref[k + 1], v_floor)
        b[row[pair_row[p]]] += 3.0 * pair_ds[p] / u
        for side in range(2):
            e = pair_entry[p, side]
            if e >= 0:
                a_data[pos_a[e]] += pair_ds[p] / (u * u * max(v_ref[entry_node[e]], v_floor))


def _signal_numpy(sp, v_ref, v_floor, a_data, b) -> None:
    vf = np.maximum(v_ref, v_floor)
    k = sp.pair_seg
    u = sp.moving[k] * vf[k] + sp.moving[k + 1] * vf[k + 1]
    b[sp.row] = sp.rhs + np.bincount(sp.pair_row, weights=3.0 * sp.pair_ds / u, minlength=sp.row.size)
    acc = np.zeros(sp.pos_a.size)
    for side in range(2):
        e = sp.pair_entry[:, side]
        has = e >= 0
        np.add.at(acc, e[has], sp.pair_ds[has] / (u[has] ** 2 * vf[sp.entry_node[e[has]]]))
    a_data[sp.pos_a] = acc


def update_numba(spec, v_ref, a_data, b, p_data) -> None:
    for sp in spec.time_tangents():
        _signal_kernel(np.ascontiguousarray(v_ref, dtype=np.float64), sp.v_floor, sp.row, sp.rhs, sp.pair_row,
                       sp.pair_seg, sp.pair_ds, sp.pair_entry, sp.entry_node, sp.pos_a, sp.moving, a_data, b)
    _update_kernel(
        np.ascontiguousarray(v_ref, dtype=np.float64), spec.v_floor,
        spec.t_node, spec.t_power, spec.t_offset, spec.t_rhs, spec.t_pos_a, spec.t_pos_b,
        spec.l_seg, spec.l_coef, spec.l_scale, spec.l_pos,
        spec.f_seg, spec.f_coef, spec.f_pos,
        a_data, b, p_data,
    )


def update_numpy(spec, v_ref, a_data, b, p_data) -> None:
    """NumPy twin of the numba kernel (same results, used by the tests)."""
    for sp in spec.time_tangents():
        _signal_numpy(sp, np.asarray(v_ref, float), sp.v_floor, a_data, b)
    v = np.maximum(v_ref[spec.t_node], spec.v_floor)
    a_data[spec.t_pos_a] = spec.t_power / (2.0 * v**3) + spec.t_offset
    b[spec.t_pos_b] = 1.5 * spec.t_power / v + spec.t_rhs
    vm = np.maximum(v_ref[spec.l_seg], v_ref[spec.l_seg + 1])
    a_data[spec.l_pos] = -2.0 * spec.l_scale * np.sqrt(spec.l_coef * vm)
    v0, v1 = v_ref[spec.f_seg], v_ref[spec.f_seg + 1]
    tot = v0 + v1
    with np.errstate(invalid="ignore", divide="ignore"):
        vbar = np.where(tot > 0, (2.0 / 3.0) * (v0 * v0 + v0 * v1 + v1 * v1) / tot, 0.0)
    p_data[spec.f_pos] = spec.f_coef * vbar


@_jit
def _start_node_z(z0, m, drag, road, f_max, p_em, p_src, aux):
    """Largest z_k+1 the cap at a segment's start node allows: ``m (z1 - z0) + drag z0 + road``
    within ``min(f_max, p_em / v0, p_src / v0 - 2 aux / (v0 + v1))`` (the auxiliary load's
    force ``P_aux dt / ds``, ``dt = 2 ds / (v0 + v1)``, depends on v1: a fixed point, whose
    map contracts by ``aux / (m v1 (v0 + v1)^2)``; iterated from above to 1e-13)."""
    v0 = math.sqrt(z0)
    if v0 <= 0.0:
        return z0 + (f_max - drag * z0 - road) / m
    cap = min(f_max, p_em / v0)
    z1 = z0 + (min(cap, p_src / v0 - aux / v0) - drag * z0 - road) / m  # v1 = v0: the share at v0
    if aux <= 0.0:
        return z1
    for _ in range(100):
        v1 = math.sqrt(max(z1, 0.0))
        z_next = z0 + (min(cap, p_src / v0 - 2.0 * aux / (v0 + v1)) - drag * z0 - road) / m
        if abs(z_next - z1) <= 1e-13 * max(abs(z1), 1.0):
            return z_next
        z1 = z_next
    return z1


@_jit
def _cubic_root(a, c, p, v0, aux, u):
    """Root of ``a u^3 - c u - p + 2 aux u / (v0 + u)`` below ``u`` (where it is positive):
    the end node's speed at the power cap ``p / u - 2 aux / (v0 + u)`` (``a u^2 - c`` the node
    force). Newton from above (the cubic is convex for u > 0, so the iterates decrease to
    the root); with ``aux`` the function is not convex, so a step that leaves the bracket
    bisects it instead."""
    lo, hi = 0.0, u
    for _ in range(100 if aux > 0.0 else 50):
        h = a * u * u * u - c * u - p
        dh = 3.0 * a * u * u - c
        if aux > 0.0:
            h += 2.0 * aux * u / (v0 + u)
            dh += 2.0 * aux * v0 / ((v0 + u) * (v0 + u))
            if h > 0.0:
                hi = u
            else:
                lo = u
            nxt = u - h / dh if dh > 0.0 else lo
            if not lo < nxt < hi:
                nxt = 0.5 * (lo + hi)
            step = u - nxt
        else:
            step = h / dh
        u -= step
        if abs(step) <= 1e-13 * u:
            break
    return u


@_jit
def max_acceleration_pass(z_cap, ds, road_start, road_end, is_stop, mass_half, drag, f_max, p_em, p_src, aux,
                          accel_max):
    """Fastest kinetic-energy profile under the traction limit, capped by ``z_cap``.

    Units are SI (N, W, m); ``mass_half`` per segment. Per segment, the largest z_k+1 whose EM force at
    both nodes j, ``mass_half (z_k+1 - z_k)/ds + drag z_j + road_j`` (the node force the SCP limits:
    ``road_start``/``road_end`` the largest road force at the segment's start/end node),
    stays within ``min(f_max, p_em / v_j, p_src / v_j - 2 aux / (v_k + v_k+1))``: the EM's torque
    and power, and what the sources feed it (``p_src``, at the wheels) less the auxiliary
    load's share of the segment, ``aux dt / ds`` (``aux`` = P_aux at the wheels), as the SCP's
    power balance and the exact check count it (the start node binds an acceleration where the
    road force falls along the segment by more than the drag rises). Brakes are
    unlimited, so z may drop to the cap at once; it accelerates at most at ``accel_max``
    (m/s^2, inf for none). Stops restart from rest. Returns -1 at a node the vehicle cannot
    reach (it cannot move off, e.g. a grade too steep), and everything after it in the
    interval.
    """
    n = z_cap.size
    z = np.zeros(n)
    stalled = False
    for k in range(n - 1):
        if is_stop[k + 1]:
            z[k + 1] = 0.0
            stalled = False
            continue
        if stalled or (z[k] <= 0.0 and not is_stop[k]):
            z[k + 1] = -1.0
            stalled = True
            continue
        z0 = z[k]
        m = mass_half[k] / ds[k]
        # decelerating (force cap at the start node): m (z1 - z0) + drag z0 + road = cap0
        z1 = _start_node_z(z0, m, drag, road_start[k], f_max, p_em, p_src, aux)
        a = m + drag  # accelerating: m (z1 - z0) + drag z1 + road <= cap(v1), i.e. a z1 - c
        c = m * z0 - road_end[k]
        z_start = z1  # the cap at the start node bounds an acceleration too
        if z1 > z0:
            # accelerating: the cap holds at the new node. Torque-limited if f_max fits there;
            # otherwise power-limited (the EM's or the sources' power, the smaller root)
            zt = (c + f_max) / a
            u = math.sqrt(zt)
            v0 = math.sqrt(z0)
            z1 = zt
            if f_max * u > p_em:
                r = _cubic_root(a, c, p_em, v0, 0.0, u)
                z1 = min(z1, r * r)
            if f_max * u > p_src - 2.0 * aux * u / (v0 + u):
                r = _cubic_root(a, c, p_src, v0, aux, u)
                z1 = min(z1, r * r)
            z1 = min(z1, z_start)
        if z1 > z0 + 2.0 * accel_max * ds[k]:
            z1 = z0 + 2.0 * accel_max * ds[k]
        if z1 > z_cap[k + 1]:
            z1 = z_cap[k + 1]
        if z1 <= 0.0:
            z[k + 1] = -1.0
            stalled = True
        else:
            z[k + 1] = z1
    return z
