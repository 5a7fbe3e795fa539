"""Numba kernels of the dynamic-programming reference (``socp.apps.dp``).

The DP solves the *original* discrete problem of docs/method.md (section 4) without convexification:
stage = node; state = (kinetic energy z = v^2, battery energy relative to the start
Delta = E_B - E_B(0)). The value function is stored on a grid of speed levels per node times
a uniform Delta grid and interpolated linearly in z and in Delta between grid points.

Controls of a segment: the next node's speed and the battery force F_B. For a pair of node
speeds (v0, v1) everything but F_B follows exactly (``segment``). The next speed is chosen
among the next node's grid levels *and* a few exact off-grid targets (``targets``): coasting
(F_t = 0, where the EM cost has its kink), the traction limit, the deceleration limit and,
off the grid, holding the speed. Without them a speed grid can only approximate coasting by
alternating traction and regeneration, which costs fuel in proportion to the level spacing.
F_B is continuous: per state it is optimised exactly against the interpolated next value
function (``inner``, convex inside each interpolation cell).

The auxiliary load ``P_aux`` (``p[AUX]``) is drawn while driving: ``P_aux dt / ds`` joins the
electric demand of a segment, as in ``socp.core.verify``. The payload on board over a segment
(a column of the per-segment array) adds to the mass in the inertia (the road force of that
array already counts it), and the battery energy a stop's dwell drains (the auxiliary load
at standstill, the battery alone) is taken at the start of the segment that leaves the stop:
the window must hold after it (``DRAIN``).

A battery-electric bus whose window cannot bind needs no battery state: the battery covers
the whole demand, ``F_B`` is the smallest feasible one (``lo_fb`` of ``segment``), and the
cost of a move is its battery energy (``backward_speed``, and ``forward`` with ``speed_only``:
value rows of length 1).

SI units throughout (N, m, m/s, J, s). Vehicle and cost parameters travel in one float64
array ``p`` indexed by the constants below.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_jit = njit(cache=True, nogil=True, error_model="numpy")

# indices into the parameter array p
M_EFF, DRAG, FM_MIN, FM_MAX, PM_MIN, PM_MAX, ETA, PB_MIN, PB_MAX, PG_MAX, CR, A0, A1, A2, DECEL, AUX = range(16)
N_PARAMS = 16
N_TARGETS = 4  # off-grid next-speed targets per state: coast, traction limit, deceleration limit, hold

INF = np.inf
# columns of the per-segment array ``froad``: the road force's mean, and how far it lies above
# (UP) and below (DOWN) the mean at the start (0) and end (1) node
# (model.physics.road_deviation_n), all with the payload's mass; the payload on board (kg);
# the battery energy the stop at the segment's start drains while the bus stands there (J)
ROAD_MEAN, ROAD_UP0, ROAD_UP1, ROAD_DOWN0, ROAD_DOWN1, PAYLOAD, DRAIN = range(7)
N_SEGMENT_COLUMNS = 7


@_jit
def _em_cap(v0, v1, hd, froad, p):
    """Largest mean EM force whose node forces (mean -+ hd plus the road's deviation) stay
    within the torque and power limits at both nodes."""
    return min(min(p[FM_MAX], p[PM_MAX] / v0) + hd - froad[ROAD_UP0],
               min(p[FM_MAX], p[PM_MAX] / v1) - hd - froad[ROAD_UP1])


@_jit
def _em_floor(v0, v1, hd, froad, p):
    """Smallest mean EM force allowed by the lower torque and power limits at both nodes."""
    return max(max(p[FM_MIN], p[PM_MIN] / v0) + hd - froad[ROAD_DOWN0],
               max(p[FM_MIN], p[PM_MIN] / v1) - hd - froad[ROAD_DOWN1])


@_jit
def segment(v0, v1, ds, froad, p):
    """Exact segment quantities for node speeds (v0, v1).

    Returns ``(ok, f_m, y, c, vbar, dt, lo_fb, hi_fb, r1)``:
    ``f_m = max(F_t, EM lower bound)`` (mean EM force; brakes take the rest),
    ``y = max(eta F_M, F_M/eta) + P_aux dt / ds`` the electric demand, ``c = R vf / V^2`` the battery loss
    per F_B^2 at the faster node vf, ``vbar`` the distance-mean speed, ``dt`` the exact time,
    ``[lo_fb, hi_fb]`` the useful range of the battery force, and ``r1`` the smallest F_B at
    which the battery alone covers the demand (F_G = 0 from there up to ``hi_fb``; +inf if
    it never does). ``ok`` is False when no power split drives the segment.
    """
    tot = v0 + v1
    nan = np.nan
    if tot <= 0.0:
        return False, nan, nan, nan, nan, nan, nan, nan, nan
    z0 = v0 * v0
    z1 = v1 * v1
    if z0 - z1 > 2.0 * ds * p[DECEL]:
        return False, nan, nan, nan, nan, nan, nan, nan, nan
    vf = max(v0, v1)
    m_eff = p[M_EFF] + froad[PAYLOAD]
    ft = m_eff * (z1 - z0) / (2.0 * ds) + froad[ROAD_MEAN] + p[DRAG] * 0.5 * (z0 + z1)
    # F_M is the segment mean; the EM force at end node j is F_M + D (z_j - z_other) / 2
    # (drag varies on the segment) plus the road force's deviation there, and torque and
    # power limits hold there at the exact omega of the node (as
    # model.physics.em_force_bounds_n and socp.core.verify)
    hd = 0.5 * p[DRAG] * (z1 - z0)
    fm_hi = _em_cap(v0, v1, hd, froad, p)
    fm_lo = _em_floor(v0, v1, hd, froad, p)
    if ft > fm_hi or fm_lo > fm_hi:
        return False, nan, nan, nan, nan, nan, nan, nan, nan
    fm = max(ft, fm_lo)
    eta = p[ETA]
    # the auxiliary load over the segment, per metre: P_aux dt / ds = 2 P_aux / (v0 + v1)
    y = max(eta * fm, fm / eta) + p[AUX] * 2.0 / tot
    c = p[CR] * vf
    gm = p[PG_MAX] / vf
    # F_G = max(0, y + c F_B^2 - F_B) <= gm  <=>  F_B >= rho1 (the smaller root)
    disc_g = 1.0 - 4.0 * c * (y - gm)
    if disc_g < 0.0:
        return False, nan, nan, nan, nan, nan, nan, nan, nan
    rho1 = 2.0 * (y - gm) / (1.0 + math.sqrt(disc_g))
    lo = max(p[PB_MIN] / vf, rho1)
    disc = 1.0 - 4.0 * c * y
    if disc >= 0.0:
        sq = math.sqrt(disc)
        r1 = 2.0 * y / (1.0 + sq)
        top = (1.0 + sq) / (2.0 * c) if c > 0.0 else INF  # F_G = 0 on [r1, top]
    else:
        r1 = INF
        top = 1.0 / (2.0 * c)  # most net electric power the battery can give
    hi = min(p[PB_MAX] / vf, top)
    if lo > hi:
        return False, nan, nan, nan, nan, nan, nan, nan, nan
    vbar = (2.0 / 3.0) * (z0 + v0 * v1 + z1) / tot
    dt = 2.0 * ds / tot
    return True, fm, y, c, vbar, dt, lo, hi, r1


@_jit
def egu_force(fb, y, c):
    """F_G = max(0, y + c F_B^2 - F_B): the EGU covers what the battery does not."""
    g = y + c * fb * fb - fb
    return g if g > 0.0 else 0.0


@_jit
def _fuel(fb, y, c, vbar, ds, a1, a2):
    g = egu_force(fb, y, c)
    return ds * (a1 * g + a2 * vbar * g * g)


@_jit
def _dpsi(f, y, c, vbar, s, a1, a2):
    """Derivative (per metre) of a1 G + a2 vbar G^2 - s F in F, on the part where G > 0."""
    g = y + c * f * f - f
    if g < 0.0:
        g = 0.0
    return (a1 + 2.0 * a2 * vbar * g) * (2.0 * c * f - 1.0) - s


@_jit
def _argmin_smooth(fl, fr, y, c, vbar, s, a1, a2):
    """Minimiser on [fl, fr] of the convex a1 G + a2 vbar G^2 - s F (G > 0 there)."""
    if fr - fl <= 0.0:
        return fl
    dl = _dpsi(fl, y, c, vbar, s, a1, a2)
    if dl >= 0.0:
        return fl
    dr = _dpsi(fr, y, c, vbar, s, a1, a2)
    if dr <= 0.0:
        return fr
    lo = fl
    hi = fr
    f = fl - dl * (fr - fl) / (dr - dl)  # secant start inside the bracket
    for _ in range(30):
        d = _dpsi(f, y, c, vbar, s, a1, a2)
        if d < 0.0:
            lo = f
        else:
            hi = f
        g = y + c * f * f - f
        if g < 0.0:
            g = 0.0
        h = 2.0 * a2 * vbar * (2.0 * c * f - 1.0) ** 2 + 2.0 * c * (a1 + 2.0 * a2 * vbar * g)
        fn = f - d / h if h > 0.0 else 0.5 * (lo + hi)
        if not (lo < fn < hi):
            fn = 0.5 * (lo + hi)
        if abs(fn - f) <= 1e-7 * (1.0 + abs(f)) or hi - lo <= 1e-7 * (1.0 + abs(f)):
            return fn
        f = fn
    return f


@_jit
def _cell_min(b, da, plo, phi, vrow, d0, dd, ds, y, c, vbar, r1, a1, a2):
    """Exact minimum over the part of interpolation cell [b, b+1] inside [plo, phi] (in
    Delta' = da - ds F_B) of fuel(F_B) + V(Delta'). Returns (cost, F_B); inf if none."""
    vb = vrow[b]
    vb1 = vrow[b + 1]
    if not (vb < INF and vb1 < INF):
        return INF, np.nan
    xb = d0 + b * dd
    x0 = max(xb, plo)
    x1 = min(xb + dd, phi)
    if x0 > x1:
        return INF, np.nan
    s = (vb1 - vb) / dd
    fl = (da - x1) / ds
    fr = (da - x0) / ds
    if fl > fr:
        fl = fr
    best = INF
    best_f = np.nan
    if fr >= r1:  # F_G = 0 part: only the value function matters
        f = max(fl, r1) if s <= 0.0 else fr
        cost = vb + s * (da - ds * f - xb)
        if cost < best:
            best = cost
            best_f = f
    if fl < r1:
        f = _argmin_smooth(fl, min(fr, r1), y, c, vbar, s, a1, a2)
        cost = _fuel(f, y, c, vbar, ds, a1, a2) + vb + s * (da - ds * f - xb)
        if cost < best:
            best = cost
            best_f = f
    return best, best_f


@_jit
def _range(da, ds, lo, hi, d0, dd, ne):
    """Delta' range [plo, phi] reachable with F_B in [lo, hi], clipped to the grid."""
    plo = da - ds * hi
    phi = da - ds * lo
    gmax = d0 + (ne - 1) * dd
    if plo < d0:
        plo = d0
    if phi > gmax:
        phi = gmax
    return plo, phi


@_jit
def inner(da, vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, a1, a2):
    """Best battery force from relative battery energy ``da`` into a next state whose value
    function over the Delta grid is ``vrow`` (linear interpolation, +inf = infeasible).

    Minimises ``ds (a1 F_G + a2 vbar F_G^2) + V(da - ds F_B)`` over F_B in [lo, hi], exactly,
    cell by cell. Returns (cost, F_B); (inf, nan) if no F_B is feasible.
    """
    best = INF
    best_f = np.nan
    plo, phi = _range(da, ds, lo, hi, d0, dd, ne)
    if plo > phi:
        return best, best_f
    bl = min(max(int(math.floor((plo - d0) / dd)), 0), ne - 2)
    bh = min(max(int(math.floor((phi - d0) / dd)), 0), ne - 2)
    for b in range(bl, bh + 1):
        cost, f = _cell_min(b, da, plo, phi, vrow, d0, dd, ds, y, c, vbar, r1, a1, a2)
        if cost < best:
            best = cost
            best_f = f
    return best, best_f


@_jit
def _offsets(lo, hi, ds, dd, drain):
    """Grid offsets m = a - b of the moves from grid point a to b whose battery force
    ``(m dd - drain) / ds`` lies in [lo, hi]: (m_lo, m_hi)."""
    return int(math.ceil((lo * ds + drain) / dd - 1e-12)), int(math.floor((hi * ds + drain) / dd + 1e-12))


@_jit
def _inner_rows(vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, a1, a2, base, out, gbuf, drain):
    """``out[a] = min(out[a], base + inner(Delta_a - drain, vrow, ...))`` for every grid
    point a (``drain``: what the stop at the segment's start takes before it; the window
    must hold after it, so a point left below the grid is infeasible).

    Same minimum as ``inner`` for each a, found faster: on the grid, F_B from node a to
    node b is ((a - b) dd - drain) / ds, so the fuel at every node offset is tabulated once
    (``gbuf``); the best node is found by a scan of additions, then only the two cells next
    to it are minimised exactly. (If the cost is unimodal in F_B, which holds wherever V is
    convex in Delta, this is the exact minimum; elsewhere a local one, still exact at every
    node. The forward pass that produces the result uses the full scan of ``inner``.)
    """
    m_lo, m_hi = _offsets(lo, hi, ds, dd, drain)
    nm = m_hi - m_lo + 1
    for m in range(max(nm, 0)):
        gbuf[m] = _fuel(((m_lo + m) * dd - drain) / ds, y, c, vbar, ds, a1, a2)
    for a in range(ne):
        da = d0 + a * dd - drain
        if da < d0 - 1e-9 * dd:
            continue  # the stop's drain leaves the battery below its window
        plo, phi = _range(da, ds, lo, hi, d0, dd, ne)
        if plo > phi:
            continue
        best = INF
        best_b = -1
        b_first = max(a - m_hi, 0)
        b_last = min(a - m_lo, ne - 1)
        for b in range(b_first, b_last + 1):
            vb = vrow[b]
            if vb < INF:
                cost = gbuf[a - b - m_lo] + vb
                if cost < best:
                    best = cost
                    best_b = b
        if best_b < 0:  # no grid node inside the range: exact scan of its cells
            cost, _ = inner(da, vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, a1, a2)
            if base + cost < out[a]:
                out[a] = base + cost
            continue
        # the two cells next to the best node, clipped to the range (so they also cover the
        # range ends beyond the outermost nodes) and split at the kink r1
        for b in (best_b - 1, best_b):
            if 0 <= b <= ne - 2:
                cost, _ = _cell_min(b, da, plo, phi, vrow, d0, dd, ds, y, c, vbar, r1, a1, a2)
                if cost < best:
                    best = cost
        if base + best < out[a]:
            out[a] = base + best


@_jit
def targets(z0, ds, froad, p, zmin, zmax, hold, out):
    """Off-grid next kinetic energies worth trying from z0 (written to ``out``; NaN = none):
    coasting (F_t = 0), the traction limit, the deceleration limit and, if ``hold``, z0."""
    for t in range(N_TARGETS):
        out[t] = np.nan
    m_eff = p[M_EFF] + froad[PAYLOAD]
    a = m_eff / (2.0 * ds) + 0.5 * p[DRAG]
    b = -m_eff * z0 / (2.0 * ds) + froad[ROAD_MEAN] + 0.5 * p[DRAG] * z0  # F_t = a z1 + b
    zc = -b / a
    if zmin <= zc <= zmax:
        out[0] = zc
    # traction limit: largest z1 with F_t(z1) <= EM upper bound at both nodes (bisection)
    v0 = math.sqrt(z0)
    lo = max(z0, zmin)
    hi = zmax
    if lo < hi:
        vh = math.sqrt(hi)
        hd = 0.5 * p[DRAG] * (hi - z0)
        cap = _em_cap(v0, vh, hd, froad, p)
        if a * hi + b > cap:  # the limit binds below zmax
            vl = math.sqrt(lo)
            hd = 0.5 * p[DRAG] * (lo - z0)
            cap = _em_cap(v0, vl, hd, froad, p)
            if a * lo + b <= cap:
                for _ in range(50):
                    mid = 0.5 * (lo + hi)
                    vm = math.sqrt(mid)
                    hd = 0.5 * p[DRAG] * (mid - z0)
                    cap = _em_cap(v0, vm, hd, froad, p)
                    if a * mid + b <= cap:
                        lo = mid
                    else:
                        hi = mid
                out[1] = lo
    zd = z0 - 2.0 * ds * p[DECEL]
    if zmin <= zd <= zmax:
        out[2] = zd
    if hold and zmin <= z0 <= zmax:
        out[3] = z0


@_jit
def _bracket(z, lev, n):
    """Index j with lev[j]^2 <= z <= lev[j+1]^2 and the weight of j+1; (-1, 0) if z is on a
    level (then use that level itself)."""
    for j in range(n):
        zj = lev[j] * lev[j]
        if abs(z - zj) <= 1e-12 * (1.0 + zj):
            return -1, 0.0
    for j in range(n - 1):
        za = lev[j] * lev[j]
        zb = lev[j + 1] * lev[j + 1]
        if za < z < zb:
            return j, (z - za) / (zb - za)
    return -1, 0.0


@_jit
def _mix(row_a, row_b, w, out):
    """Linear interpolation of two value rows (+inf if either is infeasible)."""
    finite = False
    for b in range(row_a.size):
        va = row_a[b]
        vb = row_b[b]
        if va < INF and vb < INF:
            out[b] = (1.0 - w) * va + w * vb
            finite = True
        else:
            out[b] = INF
    return finite


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _next_levels(levels, nlev, k):
    """Node k + 1's speed levels: (their count, the levels, the lowest and highest z = v^2)."""
    n1 = nlev[k + 1]
    lev1 = levels[k + 1]
    return n1, lev1, lev1[0] * lev1[0], lev1[n1 - 1] * lev1[n1 - 1]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _exact_targets(v0, ds, froad_k, p, zmin, zmax, n1, use_targets, hold, tz):
    """``targets`` from speed ``v0`` into ``tz`` when asked and node k + 1 has more than one
    level; returns how many moves they add (0 or N_TARGETS)."""
    if use_targets and n1 > 1:
        targets(v0 * v0, ds, froad_k, p, zmin, zmax, hold, tz)
        return N_TARGETS
    return 0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")  # in the hot loops
def _candidate(j, n1, lev1, value_next, tz, mixed):
    """Move j to the next node: grid level j (j < n1), or exact target ``tz[j - n1]`` with
    its value interpolated in z into ``mixed``. Returns (usable, speed, value row)."""
    if j < n1:
        return True, lev1[j], value_next[j]
    z1 = tz[j - n1]
    if not (z1 == z1):
        return False, 0.0, mixed
    jb, w = _bracket(z1, lev1, n1)
    if jb < 0:
        return False, 0.0, mixed  # on a level: already tried
    if not _mix(value_next[jb], value_next[jb + 1], w, mixed):
        return False, 0.0, mixed
    return True, math.sqrt(z1), mixed


@_jit
def backward_stage(k, i0, istep, levels, nlev, ds_arr, froad, mu_seg, p, ne, d0, dd, value, use_targets):
    """Fill ``value[k, i, :]`` for speed levels i = i0, i0 + istep, ... from ``value[k + 1]``.

    ``value[k, i, a]`` = least fuel + mu * time from node k at speed ``levels[k, i]`` and
    relative battery energy ``d0 + a dd`` (on arrival, before a stop's drain) to the end.
    Returns the number of drivable moves.
    """
    ds = ds_arr[k]
    drain = froad[k, DRAIN]
    cost_rate = p[A0] + mu_seg[k]
    n1, lev1, zmin, zmax = _next_levels(levels, nlev, k)
    gbuf = np.empty(256)  # fuel per node offset; grown when a move's F_B range needs more
    mixed = np.empty(ne)
    tz = np.empty(N_TARGETS)
    n_ok = 0
    for i in range(i0, nlev[k], istep):
        out = value[k, i]
        for a in range(ne):
            out[a] = INF
        v0 = levels[k, i]
        n_targets = _exact_targets(v0, ds, froad[k], p, zmin, zmax, n1, use_targets, False, tz)
        for j in range(n1 + n_targets):
            usable, v1, vrow = _candidate(j, n1, lev1, value[k + 1], tz, mixed)
            if not usable:
                continue
            ok, fm, y, c, vbar, dt, lo, hi, r1 = segment(v0, v1, ds, froad[k], p)
            if not ok:
                continue
            finite = False
            for b in range(ne):
                if vrow[b] < INF:
                    finite = True
                    break
            if not finite:
                continue
            n_ok += 1
            m_lo, m_hi = _offsets(lo, hi, ds, dd, drain)
            nm = m_hi - m_lo + 1
            if nm > gbuf.size:
                gbuf = np.empty(2 * nm)
            _inner_rows(vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, p[A1], p[A2], cost_rate * dt, out, gbuf, drain)
    return n_ok


@_jit
def forward(levels, nlev, ds_arr, froad, mu_seg, p, ne, d0, dd, value, use_targets, speed_only, v, f_m, f_b, f_g,
            delta):
    """Follow the optimal policy from rest with Delta = 0, both states continuous: every step
    re-optimises the next speed (grid levels and exact targets, value interpolated in z) and
    F_B (value interpolated in Delta) from the exact current state. ``speed_only``: the
    policy of ``backward_speed`` (value rows of length 1, ``ne = 1``): F_B is the smallest
    feasible battery force, ``f_g`` is 0, and the window is not checked (it cannot bind).

    Writes node speeds ``v`` (N+1,), forces ``f_m, f_b, f_g`` (N,) and the relative battery
    energy ``delta`` (N+1,, on arrival: a stop's drain is taken as the bus leaves it, the
    last stop's by the caller). Returns the first segment with no feasible move, or -1.
    """
    n = ds_arr.size
    mixed = np.empty(ne)
    tz = np.empty(N_TARGETS)
    v0 = 0.0
    da = 0.0
    v[0] = 0.0
    delta[0] = 0.0
    for k in range(n):
        ds = ds_arr[k]
        drain = froad[k, DRAIN]
        if drain > 0.0:  # a stop's dwell drains the battery before the segment; the window holds after it
            da = da - drain
            if not speed_only and da < d0 - 1e-9 * dd:
                return k
        n1, lev1, zmin, zmax = _next_levels(levels, nlev, k)
        n_targets = _exact_targets(v0, ds, froad[k], p, zmin, zmax, n1, use_targets, True, tz)
        best = INF
        best_v = -1.0
        best_f = 0.0
        best_fm = 0.0
        best_g = 0.0
        for j in range(n1 + n_targets):
            usable, v1, vrow = _candidate(j, n1, lev1, value[k + 1], tz, mixed)
            if not usable or (speed_only and not vrow[0] < INF):
                continue
            ok, fm, y, c, vbar, dt, lo, hi, r1 = segment(v0, v1, ds, froad[k], p)
            if not ok:
                continue
            if speed_only:
                f = lo
                tot = (p[A0] + mu_seg[k]) * dt + ds * lo + vrow[0]
            else:
                cst, f = inner(da, vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, p[A1], p[A2])
                tot = (p[A0] + mu_seg[k]) * dt + cst
            if tot < best:
                best = tot
                best_v = v1
                best_f = f
                best_fm = fm
                best_g = 0.0 if speed_only else egu_force(f, y, c)
        if best_v < 0.0:
            return k
        v0 = best_v
        v[k + 1] = best_v
        f_m[k] = best_fm
        f_b[k] = best_f
        f_g[k] = best_g
        da = da - ds * best_f
        delta[k + 1] = da
    return -1


@_jit
def backward_speed(k, i0, istep, levels, nlev, ds_arr, froad, mu_seg, p, value, use_targets):
    """The speed-only stage of a battery-electric bus whose window cannot bind: fill
    ``value[k, i, 0]`` for speed levels i = i0, i0 + istep, ... from ``value[k + 1]``.

    ``value[k, i, 0]`` = least battery energy + mu * time from node k at speed
    ``levels[k, i]`` to the end; the battery covers the whole demand with the smallest
    feasible force ``lo_fb`` (``segment``: the power balance with the exact loss, F_B at
    least its regenerative limit, at most its discharge limit). Returns the drivable moves.
    """
    ds = ds_arr[k]
    rate = p[A0] + mu_seg[k]
    n1, lev1, zmin, zmax = _next_levels(levels, nlev, k)
    mixed = np.empty(1)
    tz = np.empty(N_TARGETS)
    n_ok = 0
    for i in range(i0, nlev[k], istep):
        best = INF
        v0 = levels[k, i]
        n_targets = _exact_targets(v0, ds, froad[k], p, zmin, zmax, n1, use_targets, False, tz)
        for j in range(n1 + n_targets):
            usable, v1, vrow = _candidate(j, n1, lev1, value[k + 1], tz, mixed)
            if not usable or not vrow[0] < INF:
                continue
            ok, fm, y, c, vbar, dt, lo, hi, r1 = segment(v0, v1, ds, froad[k], p)
            if not ok:
                continue
            n_ok += 1
            cost = rate * dt + ds * lo + vrow[0]
            if cost < best:
                best = cost
        value[k, i, 0] = best
    return n_ok
