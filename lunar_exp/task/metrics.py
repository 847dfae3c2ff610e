"""The paper's episode metrics (7.2): one accumulator and one table of what is reported.

`EpisodeMetrics` turns the per-step diagnostics of N envs into one record per finished episode;
training (episodes spanning collector batches), evaluation and the analysis scripts all feed
it. `METRICS` is the one list of reported metrics, with labels and formats: eval.md, the
report and the console summary read it.
"""
from __future__ import annotations

import numpy as np

from lunar_exp.task.landing import PHASES
from lunar_exp.task.terminations import CAUSES

# Running statistics over the steps of an episode: name -> (diagnostic, reduction, start).
_RUNNING = {
    "min_base_height": ("base_height", np.minimum, np.inf),
    "max_ang_vel": ("ang_vel_norm", np.maximum, 0.0),
    "max_abs_roll": ("roll", lambda m, x: np.maximum(m, np.abs(x)), 0.0),
    "max_abs_pitch": ("pitch", lambda m, x: np.maximum(m, np.abs(x)), 0.0),
}
# Taken from the episode's last step (the task's diagnostics already hold episode extremes).
_FINAL = ("peak_lin_acc", "peak_ang_acc", "min_clearance", "compression")
# Per phase of the landing (paper 3.1, 7.2; the labels are monotone), as
# `phase/<phase>/<metric>`: its control steps, the largest step peaks within it (the substep
# maxima of the impact measure), the compression gained within it (m) and the largest |roll|
# or |pitch| within it (deg). A phase an episode never reached has 0 steps and 0 for the rest.
PHASE_METRICS = ("steps", "peak_lin_acc", "peak_ang_acc", "compression", "max_attitude")
# The diagnostics an accumulator reads.
READS = ("step_lin_acc", "step_ang_acc", "cause", "success", "phase", *_FINAL,
         *(key for key, _, _ in _RUNNING.values()))

# (episode metric, label, format): the reported table, in order.
METRICS = (
    ("success_rate", "success rate", "{:.2f}"),
    ("return", "evaluation return", "{:.1f}"),
    ("length", "episode length (steps)", "{:.0f}"),
    ("peak_lin_acc", "episode-peak linear acc (m/s^2)", "{:.3f}"),
    ("peak_ang_acc", "episode-peak angular acc (rad/s^2)", "{:.3f}"),
    ("mean_step_lin_acc", "mean step-peak linear acc (m/s^2)", "{:.3f}"),
    ("mean_step_ang_acc", "mean step-peak angular acc (rad/s^2)", "{:.3f}"),
    ("min_base_height", "minimum base height (m)", "{:.3f}"),
    ("min_clearance", "minimum clearance (m)", "{:.3f}"),
    ("compression", "maximum compression (m)", "{:.3f}"),
    ("max_ang_vel", "max angular velocity norm (rad/s)", "{:.3f}"),
    ("max_abs_roll", "max abs roll (deg)", "{:.2f}"),
    ("max_abs_pitch", "max abs pitch (deg)", "{:.2f}"),
)


class EpisodeMetrics:
    """Per-env running sums; `update` takes [N, T] arrays of consecutive steps."""

    def __init__(self, num_envs: int, term_names):
        self.N = num_envs
        self.term_names = list(term_names)
        self.ret = np.zeros(num_envs)
        self.length = np.zeros(num_envs, dtype=np.int64)
        self.sum_lin = np.zeros(num_envs)
        self.sum_ang = np.zeros(num_envs)
        self.terms = {k: np.zeros(num_envs) for k in self.term_names}
        self.run = {k: np.full(num_envs, start) for k, (_, _, start) in _RUNNING.items()}
        # per phase: steps, peak lin, peak ang, the compression at its last step, max attitude
        self.phases = {k: np.zeros((num_envs, len(PHASES))) for k in
                       ("steps", "peak_lin_acc", "peak_ang_acc", "compression_at_end",
                        "max_attitude")}

    def _clear(self, rows):
        for v in (self.ret, self.length, self.sum_lin, self.sum_ang, *self.terms.values(),
                  *self.phases.values()):
            v[rows] = 0
        for k, (_, _, start) in _RUNNING.items():
            self.run[k][rows] = start

    def update(self, reward: np.ndarray, done: np.ndarray, diag: dict, terms: dict
               ) -> list[tuple[int, dict]]:
        """reward, done: [N, T]; diag: diagnostic name -> [N, T] (at least READS); terms: reward
        term -> [N, T]. Returns (env index, episode record) for each episode that ended."""
        finished = []
        for t in range(reward.shape[1]):
            self.ret += reward[:, t]
            self.length += 1
            self.sum_lin += diag["step_lin_acc"][:, t]
            self.sum_ang += diag["step_ang_acc"][:, t]
            for k in self.term_names:
                self.terms[k] += terms[k][:, t]
            for name, (key, op, _) in _RUNNING.items():
                self.run[name] = op(self.run[name], diag[key][:, t])
            self._phase_step(diag, t)
            for i in np.flatnonzero(done[:, t]):
                ep = {"return": float(self.ret[i]), "length": int(self.length[i]),
                      "success": bool(diag["success"][i, t]),
                      "cause": CAUSES[int(diag["cause"][i, t])],
                      "mean_step_lin_acc": float(self.sum_lin[i] / self.length[i]),
                      "mean_step_ang_acc": float(self.sum_ang[i] / self.length[i])}
                ep.update({k: float(diag[k][i, t]) for k in _FINAL})
                ep.update({k: float(v[i]) for k, v in self.run.items()})
                ep.update({f"terms/{k}": float(v[i]) for k, v in self.terms.items()})
                ep.update(self._phase_record(i))
                finished.append((int(i), ep))
            self._clear(done[:, t])
        return finished

    def _phase_step(self, diag: dict, t: int):
        rows, k = np.arange(self.N), diag["phase"][:, t].astype(np.int64)
        p = self.phases
        p["steps"][rows, k] += 1
        for name in ("peak_lin_acc", "peak_ang_acc"):
            step = diag[name.replace("peak", "step")][:, t]      # step_lin_acc, step_ang_acc
            p[name][rows, k] = np.maximum(p[name][rows, k], step)
        p["compression_at_end"][rows, k] = diag["compression"][:, t]
        attitude = np.maximum(np.abs(diag["roll"][:, t]), np.abs(diag["pitch"][:, t]))
        p["max_attitude"][rows, k] = np.maximum(p["max_attitude"][rows, k], attitude)

    def _phase_record(self, i: int) -> dict:
        p, out, before = self.phases, {}, 0.0
        for k, name in enumerate(PHASES):
            reached = p["steps"][i, k] > 0
            out[f"phase/{name}/steps"] = int(p["steps"][i, k])
            for m in ("peak_lin_acc", "peak_ang_acc", "max_attitude"):
                out[f"phase/{name}/{m}"] = float(p[m][i, k])
            # the compression gained since the step before the phase began
            out[f"phase/{name}/compression"] = float(p["compression_at_end"][i, k] - before) \
                if reached else 0.0
            if reached:
                before = float(p["compression_at_end"][i, k])
        return out


# The target a learned policy is held to: its median episode peak this far below a baseline's.
MARGIN = 0.25


def peak_values(episodes: list[dict], limits) -> dict:
    """Per episode, in order, what the targets read (`limits`: task.limits): success (0 or 1),
    the episode peaks, and whether each peak is within its limit (0 or 1; at it counts)."""
    lin = np.array([e["peak_lin_acc"] for e in episodes], dtype=float)
    ang = np.array([e["peak_ang_acc"] for e in episodes], dtype=float)
    return {"success": np.array([float(e["success"]) for e in episodes]),
            "peak_lin_acc": lin, "peak_ang_acc": ang,
            "lin_within": (lin <= limits.lin_acc.limit).astype(float),
            "ang_within": (ang <= limits.ang_acc.limit).astype(float)}


def peak_summary(episodes: list[dict], limits) -> dict:
    """What the targets read of a set of episodes: success rate, median episode peaks and the
    share within the limits (`limits`: task.limits)."""
    v = peak_values(episodes, limits)
    return {"success": float(v["success"].mean()),
            "median_peak_lin": float(np.median(v["peak_lin_acc"])),
            "median_peak_ang": float(np.median(v["peak_ang_acc"])),
            "lin_within": float(v["lin_within"].mean()),
            "ang_within": float(v["ang_within"].mean())}


def summarize(episodes: list[dict]) -> dict:
    """Means of the numeric metrics, success rate and the share of each termination cause."""
    if not episodes:
        return {}
    out = {"episodes": len(episodes)}
    for k in episodes[0]:
        if k == "cause":
            continue
        vals = np.array([e[k] for e in episodes], dtype=float)
        out[k if k != "success" else "success_rate"] = float(vals.mean())
    for c in CAUSES[1:]:
        out[f"cause/{c}"] = float(np.mean([e["cause"] == c for e in episodes]))
    return out
