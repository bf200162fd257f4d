"""One root seed -> one independent seed per run index (numpy SeedSequence spawning).

Run ``i``'s seed is that of ``SeedSequence(root).spawn(n)[i]``, which depends only on ``root`` and
``i`` (its spawn key is ``(i,)``), never on how many runs there are or which worker runs it.
"""
from __future__ import annotations

import numpy as np


def run_seed(root: int, index: int) -> int:
    """Seed (a non-negative 63-bit int) of run ``index`` in the ensemble rooted at ``root``."""
    if index < 0:
        raise ValueError(f"run index must be >= 0, got {index}")
    child = np.random.SeedSequence(int(root), spawn_key=(int(index),))
    return int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))


def run_seeds(root: int, indices) -> list[int]:
    return [run_seed(root, i) for i in indices]
