"""Random streams as a tree, not a counter.

Env i of a run seeded s draws its episodes from the stream (s, purpose, i) of
`numpy.random.SeedSequence`: no other (seed, purpose, env index) shares it, unlike
`RandomState(s + i)`, where seeds 0 and 1 of a 16-env run share 15 streams. Both steppers
take their streams from here, so a seed means the same episodes on either backend.
"""
from __future__ import annotations

import numpy as np

# What a stream is for: training envs; "eval", the fixed episodes a result is scored on;
# "tune", the validation episodes a method may choose by (a baseline's gains, a run's periodic
# evaluation and best checkpoint), so no choice is made on the episodes that score it.
PURPOSES = {"train": 0, "eval": 1, "tune": 2}
MAX_SEED = 2**32 - 1        # seeds in [0, 2^32), as numpy and torch take them everywhere


def stream(seed: int, index: int, purpose: str = "train") -> np.random.RandomState:
    """The RandomState of env `index` (a RandomState because dm_control hands one to the
    composer task's hooks; its bit generator is seeded from the SeedSequence tree)."""
    if purpose not in PURPOSES:
        raise ValueError(f"stream purpose {purpose!r}: allowed {sorted(PURPOSES)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed={seed!r}: must be an integer in [0, 2**32)")
    seq = np.random.SeedSequence(int(seed), spawn_key=(PURPOSES[purpose], int(index)))
    return np.random.RandomState(np.random.MT19937(seq))


def streams(seed: int, n: int, purpose: str = "train", start: int = 0) -> list[np.random.RandomState]:
    """Streams of envs start .. start + n - 1 (an evaluation in rounds takes consecutive
    slices, so 64 episodes are the first 64 of 128)."""
    return [stream(seed, i, purpose) for i in range(start, start + n)]
