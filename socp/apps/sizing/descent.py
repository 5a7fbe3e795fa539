"""Two sizes or more: a projected descent whose step is each size's own model of what it saves.

The total cost's gradient in a scale is the component's price per scale ``c`` (exact, linear)
plus the energy's sensitivity ``e`` (from the solve). A bigger pack or engine saves energy
at a falling rate, so each size's ``-e`` is modelled as a power of the scale,
``-e(x) = b x^-p``, fitted through the best size and the latest other size evaluated that
differs from it in that size alone (``p`` from the two; before there are two, ``P_START``): the model's optimum ``-e(x) = c`` is where
the step goes. Where ``e >= 0`` (a bigger component costs energy too: the generator's idle
fuel) the size goes to its lower bound. A size at a bound whose gradient points out of the
bounds stays there. The step has the sign of ``-g`` in every size, so it descends; after a
trial that does not lower the cost, the next step, from the best size with the model refitted
through the trial, is at most half as long. Once a trial could not drive every route (a
wall), steps move one size at a time, the one that can gain most first: which size ran into
the wall is not known, and a size the wall does not concern should not shrink its step with
the one it does. A wall met moving one size bounds that size (a smaller component is no
more feasible, as for the cutting planes): a step beyond it goes halfway to it instead.

Against L-BFGS-B (the method before): its first step is ``-g`` in sizes normalised to their
bounds, blind to the scale of the cost; its quasi-Newton secants span the whole first jump,
where the saving's curvature falls several-fold (the pack's ``-e`` from 2.93 to 0.59 EUR/100
km per unit of scale between 1 and 2.7 on the built-in line's first 6 intervals). The
power model lands near the optimum from the first size's sensitivities alone.

Stopping: the projected gradient below ``gtol`` (per unit of the normalised sizes, relative
to the cost), the step below ``xtol`` of the bounds in every size, or the most the step can gain
(``-g . d``: a convex cost lies above its tangent) below ``ftol`` of the cost: the SCP's
tolerance leaves about 1e-5 of noise in the energy, so an evaluation for less is spent on
noise.
"""

from __future__ import annotations

import math

import numpy as np

METHOD = "model descent"
P_START = 1.5  # the saving's exponent before two sizes are known (1.4-1.7 measured on the built-in line)
P_RANGE = (0.3, 5.0)  # a fitted exponent is held within this (noise on two nearby sizes)


def _exponent(best, others, key: str, price: float) -> float:
    """``p`` of ``-e = b x^-p`` through the best size and the latest other one that differs
    from it in size ``key`` alone and saves energy there too; ``P_START`` when there is none
    (a pair that also moved another size mixes in that size's effect on this one's saving:
    on the test line's 1 -> 1.5 pack with the generator 1 -> 0.3 the saving grew, p < 0)."""
    x_b, e_b = best.sizes[key], best.gradient[key] - price
    same = {k: v for k, v in best.sizes.items() if k != key}
    for q in reversed(others):
        if not q.feasible or q.gradient is None or q.sizes[key] == x_b or \
                any(q.sizes[k] != v for k, v in same.items()):
            continue
        e_q = q.gradient[key] - price
        if e_q < 0 and e_b < 0:
            p = (math.log(-e_q) - math.log(-e_b)) / (math.log(x_b) - math.log(q.sizes[key]))
            return float(np.clip(p, *P_RANGE))
    return P_START


def model_step(best, others, keys, lo, hi, prices) -> tuple[np.ndarray, np.ndarray]:
    """(the step in scales, the gradient) from ``best``: each free size to its model's
    optimum, within the bounds; a size held at a bound its gradient points out of: 0."""
    x = np.array([best.sizes[k] for k in keys])
    g = np.array([best.gradient[k] for k in keys])
    target = x.copy()
    for i, k in enumerate(keys):
        held = (x[i] <= lo[i] and g[i] > 0) or (x[i] >= hi[i] and g[i] < 0)
        if held or g[i] == 0:
            continue
        e = g[i] - prices[i]
        if e >= 0 or prices[i] <= 0:  # no saving to trade (or nothing to pay): to the bound g points at
            target[i] = lo[i] if g[i] > 0 else hi[i]
        else:
            target[i] = x[i] * (-e / prices[i]) ** (1.0 / _exponent(best, others, k, prices[i]))
    return np.clip(target, lo, hi) - x, g


def descend(evaluate, start, keys, lo, hi, ftol: float, gtol: float, xtol: float,
            max_evaluations: int) -> tuple[int, str]:
    """From ``start`` (a feasible point with its gradient), minimise the total cost over the
    box ``[lo, hi]`` of ``keys``; ``evaluate(sizes)`` returns a point (``search._Evaluations``).
    Returns (accepted steps, the reason to stop)."""
    from .costs import COMPONENTS

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    width = hi - lo
    best, iterations, reach = start, 0, math.inf  # reach: the longest step allowed (normalised, max-norm)
    walled, tried = False, set()  # a wall seen; the sizes moved alone since the last step taken
    floor, ceiling = np.full(lo.size, -math.inf), np.full(lo.size, math.inf)  # walls met moving one size
    while len(evaluate.history) < max_evaluations:
        prices = [best.components[COMPONENTS[k][0]]["per_scale_eur_per_100km"] for k in keys]
        others = [q for q in evaluate.history if q is not best]
        d, g = model_step(best, others, keys, lo, hi, prices)
        x = np.array([best.sizes[k] for k in keys])
        # a size no more feasible beyond a wall it met: halfway to it instead
        t = np.where(x + d <= floor, 0.5 * (floor + x), np.where(x + d >= ceiling, 0.5 * (ceiling + x), x + d))
        d = np.where(d != 0, t - x, 0.0)
        if not np.all(np.isfinite(g)):  # a sensitivity the solve could not give: no direction to go
            return iterations, "NO FINITE GRADIENT AT THE BEST SIZE"
        free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
        if not np.any(free) or np.max(np.abs(g[free]) * width[free]) <= gtol * abs(best.total):
            return iterations, f"PROJECTED GRADIENT BELOW {gtol:g} OF THE COST"
        longest = np.max(np.abs(d) / width)
        if longest > reach:
            d *= reach / longest
        if np.all(np.abs(d) < xtol * width):
            return iterations, f"STEP BELOW {xtol:g} OF THE BOUNDS FROM THE BEST SIZE"
        if -float(g @ d) <= ftol * abs(best.total):
            return iterations, f"THE STEP CAN GAIN LESS THAN {ftol:g} OF THE COST"
        untried = [i for i in np.flatnonzero(d) if i not in tried]
        if walled and np.count_nonzero(d) > 1 and untried:
            # which size ran into the wall is not known: one size at a time, the one whose
            # step can gain most first (a size the wall does not concern then reaches its
            # own optimum instead of shrinking with the one it does)
            i = max(untried, key=lambda j: -g[j] * d[j])
            d = np.where(np.arange(d.size) == i, d, 0.0)
            tried.add(i)
        trial = evaluate(dict(zip(keys, map(float, np.clip(x + d, lo, hi)))))
        if trial.feasible and trial.total < best.total:
            best, reach, tried = trial, math.inf, set()
            iterations += 1
        elif trial.infeasible and np.count_nonzero(d) == 1:  # this size's wall (the others held; a solve
            # that failed otherwise is no wall: back towards the best size, below)
            walled = True
            i = int(np.flatnonzero(d)[0])
            if d[i] < 0:
                floor[i] = max(floor[i], x[i] + d[i])
            else:
                ceiling[i] = min(ceiling[i], x[i] + d[i])
        else:  # back towards the best size, the model refitted through the trial
            walled |= trial.infeasible
            reach = 0.5 * np.max(np.abs(d) / width)
    return iterations, "EVALUATION LIMIT"


__all__ = ["METHOD", "P_START", "descend", "model_step"]
