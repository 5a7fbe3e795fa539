"""Numba kernels of the dynamic-programming reference (``socp.dp``).

The DP solves the *original* discrete problem of DESIGN.md Sec. 4 without convexification:
stage = node, states = (node speed level i, relative battery energy Delta = E_B - E_B(0)).
For a segment between speed levels (v0, v1) everything but the battery force follows
exactly from the two speeds (``segment``); the battery force F_B is a continuous control,
optimised per state against the next stage's value function, linearly interpolated on a
uniform Delta grid (``inner``). SI units throughout (N, m, m/s, J, s).

Vehicle and cost parameters travel in one float64 array ``p`` indexed by the constants
below, so the kernels have short signatures.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_jit = njit(cache=True, nogil=True, error_model="numpy")

# indices into the parameter array p
M_EFF, DRAG, FM_MIN, FM_MAX, PM_MIN, PM_MAX, ETA, PB_MIN, PB_MAX, PG_MAX, CR, A0, A1, A2, DECEL = range(15)
N_PARAMS = 15

INF = np.inf


@_jit
def segment(v0, v1, ds, froad, p):
    """Exact segment quantities for node speeds (v0, v1).

    Returns ``(ok, f_m, y, c, vbar, dt, lo_fb, hi_fb, r1)``:
    ``f_m = max(F_t, EM lower bound)`` (mean EM force; brakes take the rest), ``y = max(eta F_M, F_M/eta)``
    the electric demand, ``c = R vf / V^2`` the battery loss per F_B^2 at the faster node
    vf, ``vbar`` the distance-mean speed, ``dt`` the exact time, ``[lo_fb, hi_fb]`` the
    useful range of the battery force, and ``r1`` the smallest F_B at which the battery
    alone covers the demand (F_G = 0 from there up to ``hi_fb``; +inf if it never does).
    ``ok`` is False when no power split drives the segment (or it takes infinite time).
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
    ft = p[M_EFF] * (z1 - z0) / (2.0 * ds) + froad + p[DRAG] * 0.5 * (z0 + z1)
    # F_M is the segment mean; the EM force at end node j is F_M + D (z_j - z_other) / 2
    # (drag varies on the segment), and torque and power limits hold there at the exact
    # omega of the node (as assemble.fixed_speed.em_force_bounds_n and socp.verify)
    hd = 0.5 * p[DRAG] * (z1 - z0)
    fm_hi = min(min(p[FM_MAX], p[PM_MAX] / v0) + hd, min(p[FM_MAX], p[PM_MAX] / v1) - hd)
    fm_lo = max(max(p[FM_MIN], p[PM_MIN] / v0) + hd, max(p[FM_MIN], p[PM_MIN] / v1) - hd)
    if ft > fm_hi or fm_lo > fm_hi:
        return False, nan, nan, nan, nan, nan, nan, nan, nan
    fm = max(ft, fm_lo)
    eta = p[ETA]
    y = max(eta * fm, fm / eta)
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
def inner(da, vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, a1, a2):
    """Best battery force from relative battery energy ``da`` into a next state whose value
    function over the Delta grid is ``vrow`` (linear interpolation, +inf = infeasible).

    Minimises ``ds (a1 F_G + a2 vbar F_G^2) + V(da - ds F_B)`` over F_B in [lo, hi], exactly
    cell by cell (convex in F_B inside a cell). Returns (cost, F_B); (inf, nan) if none.
    """
    best = INF
    best_f = np.nan
    plo = da - ds * hi
    phi = da - ds * lo
    gmax = d0 + (ne - 1) * dd
    if plo < d0:
        plo = d0
    if phi > gmax:
        phi = gmax
    if plo > phi:
        return best, best_f
    bl = int(math.floor((plo - d0) / dd))
    bh = int(math.floor((phi - d0) / dd))
    if bl < 0:
        bl = 0
    if bh > ne - 2:
        bh = ne - 2
    for b in range(bl, bh + 1):
        vb = vrow[b]
        vb1 = vrow[b + 1]
        if not (vb < INF and vb1 < INF):
            continue
        xb = d0 + b * dd
        x0 = max(xb, plo)
        x1 = min(xb + dd, phi)
        if x0 > x1:
            continue
        s = (vb1 - vb) / dd
        fl = (da - x1) / ds
        fr = (da - x0) / ds
        if fl > fr:
            fl = fr
        if fr >= r1:  # F_G = 0 part: only the value function matters
            f = max(fl, r1) if s <= 0.0 else fr
            cost = vb + s * (da - ds * f - xb)
            if cost < best:
                best = cost
                best_f = f
        if fl < r1:
            f = _argmin_smooth(fl, min(fr, r1), y, c, vbar, s, a1, a2)
            g = egu_force(f, y, c)
            cost = ds * (a1 * g + a2 * vbar * g * g) + vb + s * (da - ds * f - xb)
            if cost < best:
                best = cost
                best_f = f
    return best, best_f


@_jit
def backward_stage(k, i0, istep, levels, nlev, ds_arr, froad, mu_seg, p, ne, d0, dd, value):
    """Fill ``value[k, i, :]`` for speed levels i = i0, i0 + istep, ... from ``value[k + 1]``.

    ``value[k, i, a]`` = least fuel + mu * time from node k at speed ``levels[k, i]`` and
    relative battery energy ``d0 + a dd`` to the end (charge balance at the end).
    Returns the number of (i, j) transitions that are drivable.
    """
    ds = ds_arr[k]
    cost_rate = p[A0] + mu_seg[k]
    n_ok = 0
    for i in range(i0, nlev[k], istep):
        for a in range(ne):
            value[k, i, a] = INF
        v0 = levels[k, i]
        for j in range(nlev[k + 1]):
            ok, fm, y, c, vbar, dt, lo, hi, r1 = segment(v0, levels[k + 1, j], ds, froad[k], p)
            if not ok:
                continue
            vrow = value[k + 1, j]
            finite = False
            for b in range(ne):
                if vrow[b] < INF:
                    finite = True
                    break
            if not finite:
                continue
            n_ok += 1
            base = cost_rate * dt
            for a in range(ne):
                cst, _ = inner(d0 + a * dd, vrow, ne, d0, dd, ds, y, c, vbar, lo, hi, r1, p[A1], p[A2])
                tot = base + cst
                if tot < value[k, i, a]:
                    value[k, i, a] = tot
    return n_ok


@_jit
def forward(levels, nlev, ds_arr, froad, mu_seg, p, ne, d0, dd, value, idx, f_m, f_b, f_g, delta):
    """Follow the optimal policy from rest with Delta = 0, with Delta continuous (no
    rounding to the grid: every step re-optimises F_B against the interpolated value).

    Writes speed-level indices ``idx`` (N+1,), forces ``f_m, f_b, f_g`` (N,) and the
    relative battery energy ``delta`` (N+1,). Returns the first segment with no feasible
    move, or -1 on success.
    """
    n = ds_arr.size
    i = 0
    da = 0.0
    idx[0] = 0
    delta[0] = 0.0
    for k in range(n):
        ds = ds_arr[k]
        best = INF
        best_j = -1
        best_f = 0.0
        best_fm = 0.0
        best_g = 0.0
        for j in range(nlev[k + 1]):
            ok, fm, y, c, vbar, dt, lo, hi, r1 = segment(levels[k, i], levels[k + 1, j], ds, froad[k], p)
            if not ok:
                continue
            cst, f = inner(da, value[k + 1, j], ne, d0, dd, ds, y, c, vbar, lo, hi, r1, p[A1], p[A2])
            tot = (p[A0] + mu_seg[k]) * dt + cst
            if tot < best:
                best = tot
                best_j = j
                best_f = f
                best_fm = fm
                best_g = egu_force(f, y, c)
        if best_j < 0:
            return k
        i = best_j
        idx[k + 1] = i
        f_m[k] = best_fm
        f_b[k] = best_f
        f_g[k] = best_g
        da = da - ds * best_f
        delta[k + 1] = da
    return -1
