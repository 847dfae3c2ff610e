"""Episode records out of collected or evaluated TensorDicts: a thin adapter that hands the
("next", ...) reward, done flags, diagnostics and reward terms of [N, T] steps to the one
accumulator, lunar_exp.task.metrics.EpisodeMetrics."""
from __future__ import annotations

from lunar_exp.envs.torchrl_env import DIAGNOSTIC_NAMES
from lunar_exp.task.metrics import READS, EpisodeMetrics

_DIAG_INDEX = {k: DIAGNOSTIC_NAMES.index(k) for k in READS}


class EpisodeTracker:
    def __init__(self, num_envs: int, term_names):
        self.N = num_envs
        self.term_names = list(term_names)
        self.metrics = EpisodeMetrics(num_envs, term_names)

    def update(self, td) -> list[dict]:
        """td: [N, T] or [T] (a single env) with the usual ("next", ...) entries."""
        return [ep for _, ep in self.update_indexed(td)]

    def update_indexed(self, td) -> list[tuple[int, dict]]:
        """Like update, each finished episode with the index of its env."""
        if td.batch_dims == 1:
            td = td.unsqueeze(0)
        nxt = td.get("next")
        shape = (self.N, td.shape[1])
        reward = nxt.get("reward").reshape(shape).cpu().numpy()
        done = nxt.get("done").reshape(shape).cpu().numpy()
        diag = nxt.get("diagnostics").reshape(*shape, -1).cpu().numpy()
        terms = nxt.get("reward_terms").reshape(*shape, -1).cpu().numpy()
        return self.metrics.update(reward, done,
                                   {k: diag[..., i] for k, i in _DIAG_INDEX.items()},
                                   {k: terms[..., i] for i, k in enumerate(self.term_names)})


def first_episodes(td, num_envs: int, term_names) -> list[dict]:
    """The first finished episode of each env in an evaluation rollout [N, T], in env order
    (episode i is env i's, i.e. its seed stream's, whichever finished first)."""
    first = {}
    for i, ep in EpisodeTracker(num_envs, term_names).update_indexed(td):
        first.setdefault(i, ep)
    return [first[i] for i in sorted(first)]
