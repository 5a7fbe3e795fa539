"""The derivative of the re-linearised values with respect to the reference speed.

``relinearise`` (``kernels.py``) rewrites a few entries of ``A.data``, ``b`` and ``P.data``
from the node speeds ``v_ref``; each depends on one or a few nodes. This gives their partial
derivatives in the same places, as triplets (position, node, d value / d v_ref[node]), for
the implicit differentiation of the SCP's fixed point (``core/sensitivity.py``). Where a
value is floored (``v_ref < v_floor``) or is the larger of two speeds, the derivative is the
one-sided one of the branch the kernel takes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .problem import ConicProblem


@dataclass
class Triplets:
    """``d value[pos] / d v_ref[node] = val`` (positions may repeat: add them up)."""

    pos: np.ndarray
    node: np.ndarray
    val: np.ndarray


@dataclass
class ReferenceDerivative:
    a: Triplets  # positions in A.data
    b: Triplets  # rows of b
    p: Triplets  # positions in P.data


def _join(parts: list[tuple]) -> Triplets:
    if not parts:
        return Triplets(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    pos, node, val = zip(*parts)
    return Triplets(np.concatenate(pos).astype(np.int64), np.concatenate(node).astype(np.int64),
                    np.concatenate(val).astype(float))


def reference_derivative(problem: ConicProblem, v_ref: np.ndarray) -> ReferenceDerivative:
    """Partial derivatives of every value ``relinearise(problem, v_ref)`` writes (the
    proximal term left out: it and its gradient vanish at a fixed point)."""
    spec = problem.update
    v_ref = np.asarray(v_ref, dtype=float)
    floor = spec.v_floor
    a, b, p = [], [], []
    # tangent rows: P/(2 v^3) + offset on z, 3P/(2v) + rhs on b
    v = v_ref[spec.t_node]
    live = v > floor
    vl = np.where(live, v, 1.0)
    a.append((spec.t_pos_a, spec.t_node, np.where(live, -1.5 * spec.t_power / vl**4, 0.0)))
    b.append((spec.t_pos_b, spec.t_node, np.where(live, -1.5 * spec.t_power / vl**2, 0.0)))
    # loss cones: -2 l_scale sqrt(c vm), vm the faster node of the segment
    v0, v1 = v_ref[spec.l_seg], v_ref[spec.l_seg + 1]
    vm = np.maximum(v0, v1)
    node = np.where(v0 >= v1, spec.l_seg, spec.l_seg + 1)
    with np.errstate(divide="ignore"):
        d = np.where(vm > 0, -spec.l_scale * np.sqrt(spec.l_coef / np.where(vm > 0, vm, 1.0)), 0.0)
    a.append((spec.l_pos, node, d))
    # fuel quadratic: f_coef * (2/3) (v0^2 + v0 v1 + v1^2) / (v0 + v1)
    v0, v1 = v_ref[spec.f_seg], v_ref[spec.f_seg + 1]
    tot = v0 + v1
    safe = np.where(tot > 0, tot, 1.0) ** 2
    for nodes, mine, other in ((spec.f_seg, v0, v1), (spec.f_seg + 1, v1, v0)):
        p.append((spec.f_pos, nodes, np.where(tot > 0, spec.f_coef * (2.0 / 3.0) * (mine**2 + 2 * mine * other) / safe, 0.0)))
    for sp in spec.time_tangents():
        _signal_derivative(sp, v_ref, sp.v_floor, a, b)
    return ReferenceDerivative(_join(a), _join(b), _join(p))


def _signal_derivative(sp, v_ref, floor, a: list, b: list) -> None:
    """Time tangent rows (``kernels._signal_numpy``): b += 3 ds / u, entry += ds / (u^2 v_node)."""
    vf = np.maximum(v_ref, floor)
    live = (v_ref > floor).astype(float)
    k = sp.pair_seg
    u = sp.moving[k] * vf[k] + sp.moving[k + 1] * vf[k + 1]
    du = [sp.moving[k] * live[k], sp.moving[k + 1] * live[k + 1]]  # d u / d v at the two nodes
    for side, nodes in ((0, k), (1, k + 1)):
        b.append((sp.row[sp.pair_row], nodes, -3.0 * sp.pair_ds / u**2 * du[side]))
    for side in range(2):
        e = sp.pair_entry[:, side]
        has = e >= 0
        e, ds, uu = e[has], sp.pair_ds[has], u[has]
        ve = vf[sp.entry_node[e]]
        for end, nodes in ((0, k[has]), (1, k[has] + 1)):
            a.append((sp.pos_a[e], nodes, -2.0 * ds * du[end][has] / (uu**3 * ve)))
        a.append((sp.pos_a[e], sp.entry_node[e], -ds * live[sp.entry_node[e]] / (uu**2 * ve**2)))
