"""Build scipy CSC matrices straight from index arrays, remembering where each entry lands.

The SCP update rewrites entries of ``A.data`` / ``P.data`` in place, so every triplet's
position in ``.data`` must be known. Triplets are given block by block as flat arrays
(no per-node Python loop); the matrix is formed by one stable sort.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..model.errors import InternalError


class Triplets:
    """Accumulates ``(row, col, value)`` blocks and the right-hand side ``b`` row by row."""

    def __init__(self, n_cols: int):
        self.n_cols = n_cols
        self._rows: list[np.ndarray] = []
        self._cols: list[np.ndarray] = []
        self._vals: list[np.ndarray] = []
        self._b: list[np.ndarray] = []
        self.n_rows = 0
        self.n_entries = 0

    def rows(self, b: np.ndarray) -> int:
        """Append ``len(b)`` rows with right-hand side ``b``; returns the first row index."""
        first = self.n_rows
        b = np.asarray(b, dtype=float)
        self._b.append(b)
        self.n_rows += b.size
        return first

    def add(self, rows, cols, vals) -> np.ndarray:
        """Add entries (broadcast together); entries with ``col < 0`` are dropped (eliminated
        variables, e.g. the speed state at a stop). Returns the entry numbers of those kept."""
        rows, cols, vals = np.broadcast_arrays(np.asarray(rows, np.int64), np.asarray(cols, np.int64), np.asarray(vals, float))
        keep = cols >= 0
        rows, cols, vals = rows[keep], cols[keep], vals[keep]
        self._rows.append(rows)
        self._cols.append(cols)
        self._vals.append(vals)
        ids = np.arange(self.n_entries, self.n_entries + rows.size)
        self.n_entries += rows.size
        return ids

    def build(self, like: tuple[sp.csc_matrix, np.ndarray] | None = None) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
        """Return ``(A, b, position)`` where ``A.data[position[e]]`` holds entry ``e``.
        ``like = (A, position)`` of an earlier build: where these triplets are that build's
        entries in the same order (another vehicle on the same grid), its ``position`` is
        reused without the sort (checked entry by entry, else sorted afresh)."""
        rows = np.concatenate(self._rows) if self._rows else np.zeros(0, np.int64)
        cols = np.concatenate(self._cols) if self._cols else np.zeros(0, np.int64)
        vals = np.concatenate(self._vals) if self._vals else np.zeros(0)
        b = np.concatenate(self._b) if self._b else np.zeros(0)
        shape = (self.n_rows, self.n_cols)
        if like is not None and same_entries(like, rows, cols, shape):
            old, position = like
            data = np.empty(vals.size)
            data[position] = vals
            return sp.csc_matrix((data, old.indices.copy(), old.indptr.copy()), shape=shape), b, position
        A, position = csc_from_triplets(rows, cols, vals, shape)
        return A, b, position


def same_entries(like: tuple[sp.csc_matrix, np.ndarray], rows: np.ndarray, cols: np.ndarray, shape) -> bool:
    """Entry ``e`` at ``(rows[e], cols[e])`` lands where ``like = (A, position)`` put its
    entry ``e``: the same pattern, built in the same order (so sorted, without duplicates)."""
    A, position = like
    if A.shape != shape or position.size != rows.size or A.nnz != rows.size:
        return False
    col_of_entry = np.repeat(np.arange(shape[1], dtype=np.int64), np.diff(A.indptr))
    return bool(np.array_equal(A.indices[position], rows) and np.array_equal(col_of_entry[position], cols))


def csc_from_triplets(rows, cols, vals, shape) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC with sorted indices and explicit zeros kept; duplicates are a bug and raise."""
    order = np.lexsort((rows, cols))
    r, c = rows[order], cols[order]
    if r.size > 1:
        dup = (np.diff(r) == 0) & (np.diff(c) == 0)
        if dup.any():
            i = np.flatnonzero(dup)[0]
            raise InternalError(f"duplicate matrix entry at ({r[i]}, {c[i]})")
    indptr = np.searchsorted(c, np.arange(shape[1] + 1)).astype(np.int64)
    A = sp.csc_matrix((vals[order], r.astype(np.int64), indptr), shape=shape)
    position = np.empty(order.size, dtype=np.int64)
    position[order] = np.arange(order.size)
    return A, position
