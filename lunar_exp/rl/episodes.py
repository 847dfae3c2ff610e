"""Per-episode metrics (paper 7.2) from collected or evaluated steps.

One tracker serves training (episodes spanning collector batches) and evaluation (a rollout):
feed it [N, T] tensordicts of consecutive steps of N envs; it returns each finished episode."""
from __future__ import annotations

import numpy as np

from lunar_exp.task.landing import CAUSES

# Running statistics over the steps of an episode: name -> (info key, reduction, start value).
_RUNNING = {
    "min_base_height": ("base_height", np.minimum, np.inf),
    "max_ang_vel": ("ang_vel_norm", np.maximum, 0.0),
    "max_abs_roll": ("roll", lambda m, x: np.maximum(m, np.abs(x)), 0.0),
    "max_abs_pitch": ("pitch", lambda m, x: np.maximum(m, np.abs(x)), 0.0),
}
# Taken from the episode's last step (the info already holds episode extremes).
_FINAL = ("peak_lin_acc", "peak_ang_acc", "min_clearance", "compression")


class EpisodeTracker:
    def __init__(self, num_envs: int, term_names):
        self.N = num_envs
        self.term_names = list(term_names)
        self.ret = np.zeros(num_envs)
        self.length = np.zeros(num_envs, dtype=np.int64)
        self.sum_lin = np.zeros(num_envs)
        self.sum_ang = np.zeros(num_envs)
        self.terms = {k: np.zeros(num_envs) for k in self.term_names}
        self.run = {k: np.full(num_envs, start) for k, (_, _, start) in _RUNNING.items()}

    def _clear(self, rows):
        for v in (self.ret, self.length, self.sum_lin, self.sum_ang, *self.terms.values()):
            v[rows] = 0
        for k, (_, _, start) in _RUNNING.items():
            self.run[k][rows] = start

    def update(self, td) -> list[dict]:
        """td: [N, T] or [T] (a single env) with the usual ("next", ...) entries."""
        return [ep for _, ep in self.update_indexed(td)]

    def update_indexed(self, td) -> list[tuple[int, dict]]:
        """Like update, each finished episode with the index of its env."""
        if td.batch_dims == 1:
            td = td.unsqueeze(0)
        nxt = td.get("next")

        def arr(key):
            return nxt.get(key).reshape(self.N, td.shape[1], -1)[..., 0].cpu().numpy()

        reward, done = arr("reward"), arr("done").astype(bool)
        info = {k: arr(("info", k)) for k in ("base_height", "ang_vel_norm", "roll", "pitch",
                                              "step_lin_acc", "step_ang_acc", "cause",
                                              "success", *_FINAL)}
        terms = {k: arr(("terms", k)) for k in self.term_names}
        finished = []
        for t in range(td.shape[1]):
            self.ret += reward[:, t]
            self.length += 1
            self.sum_lin += info["step_lin_acc"][:, t]
            self.sum_ang += info["step_ang_acc"][:, t]
            for k in self.term_names:
                self.terms[k] += terms[k][:, t]
            for name, (key, op, _) in _RUNNING.items():
                self.run[name] = op(self.run[name], info[key][:, t])
            for i in np.flatnonzero(done[:, t]):
                ep = {"return": float(self.ret[i]), "length": int(self.length[i]),
                      "success": bool(info["success"][i, t]),
                      "cause": CAUSES[int(info["cause"][i, t])],
                      "mean_step_lin_acc": float(self.sum_lin[i] / self.length[i]),
                      "mean_step_ang_acc": float(self.sum_ang[i] / self.length[i])}
                ep.update({k: float(info[k][i, t]) for k in _FINAL})
                ep.update({k: float(v[i]) for k, v in self.run.items()})
                ep.update({f"terms/{k}": float(v[i]) for k, v in self.terms.items()})
                finished.append((int(i), ep))
            self._clear(done[:, t])
        return finished


def summarize(episodes: list[dict]) -> dict:
    """Means of the numeric metrics, success rate and the share of each termination cause."""
    if not episodes:
        return {}
    out = {"episodes": len(episodes)}
    for k, v in episodes[0].items():
        if k in ("cause",):
            continue
        vals = np.array([e[k] for e in episodes], dtype=float)
        out[k if k != "success" else "success_rate"] = float(vals.mean())
    for c in CAUSES[1:]:
        out[f"cause/{c}"] = float(np.mean([e["cause"] == c for e in episodes]))
    return out


def first_episodes(td, num_envs: int, term_names) -> list[dict]:
    """The first finished episode of each env in an evaluation rollout [N, T]."""
    seen, out = set(), []
    for i, ep in EpisodeTracker(num_envs, term_names).update_indexed(td):
        if i not in seen:
            seen.add(i)
            out.append(ep)
    return out
