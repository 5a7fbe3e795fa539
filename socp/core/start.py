"""A start for the SCP handed down from elsewhere (a coarser grid, a neighbouring case)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Start:
    v_ref_mps: np.ndarray  # first reference, one speed per node of the grid it is for
    forces_n: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (F_M, F_G, F_B) per segment, N
    source: object = None  # what it came from (e.g. the coarser level's Result)
