"""Shared by the experiment scripts: policies by name, scenario randomization."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from lunar_exp.config import compose

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def write_result(name: str, result: dict, md: list[str]) -> None:
    """experiments/results/NAME.json (the data) and NAME.md (its table, also printed)."""
    from lunar_exp import jsonio

    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(jsonio.dumps(result, indent=1))
    (RESULTS / f"{name}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


def policies(checkpoint: str | None) -> dict:
    """name -> policy module: always the nominal posture, plus a checkpoint when given."""
    from lunar_exp.evaluate import load_policy

    out = {"nominal": load_policy(compose(["policy=nominal"], config_name="evaluate"))[0]}
    if checkpoint:
        cfg = compose(["policy=checkpoint", f"checkpoint={checkpoint}"], config_name="evaluate")
        out["learned"] = load_policy(cfg)[0]
    return out


def tune_episodes(cfg, policy, episodes: int, seed: int, randomization=None,
                  purpose: str = "tune") -> list[dict]:
    """Deterministic episodes of `policy` on fresh envs of the "tune" seed stream (never an
    evaluation episode): what the tuning and selection scripts score. purpose="eval": the
    episodes lunar_exp.evaluate scores, for a script that reports what it chose."""
    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.rl.policies import evaluate_policy

    rand = scenario_randomization(cfg) if randomization is None else randomization
    env = make_env(cfg, episodes, seed=seed, randomization=rand, purpose=purpose)
    try:
        return evaluate_policy(env, policy, episodes, int(cfg.env.episode_steps))
    finally:
        env.close()


def policy_overrides(which: str) -> list[str]:
    """Evaluate-config overrides selecting `which`: a baseline name or a checkpoint path."""
    from lunar_exp.evaluate import BASELINES

    return [f"policy={which}"] if which in BASELINES else ["policy=checkpoint",
                                                           f"checkpoint={which}"]


def policy_episodes(overrides: list[str], episodes: int, seed: int,
                    purpose: str = "tune") -> list[dict]:
    """tune_episodes of the policy that evaluate-config `overrides` select (policy=...,
    checkpoint=..., controller gains), under the config it runs with (evaluate.policy_config:
    the baselines about the nominal posture)."""
    from lunar_exp.evaluate import load_policy, policy_config

    cfg = policy_config(compose(overrides, config_name="evaluate"))
    return tune_episodes(cfg, load_policy(cfg)[0], episodes, seed, purpose=purpose)


def latin_hypercube(n: int, dim: int, rng) -> np.ndarray:
    """(n, dim) points in the unit cube, one per row and column stratum."""
    return (rng.permuted(np.tile(np.arange(n), (dim, 1)), axis=1).T + rng.random((n, dim))) / n


def nelder_mead(objective, u: np.ndarray, budget: int) -> None:
    """Nelder-Mead in the unit cube from u (a simplex of 0.1 steps, inward near the top)."""
    from scipy.optimize import minimize

    simplex = [u] + [u + 0.1 * e * np.where(u > 0.85, -1, 1) for e in np.eye(len(u))]
    minimize(objective, u, method="Nelder-Mead",
             options={"maxfev": budget, "initial_simplex": np.array(simplex),
                      "xatol": 1e-3, "fatol": 1e-5})


def sweep(axes: list[str], seeds: str, frames: int, launcher: str, sweep_dir: str,
          overrides: list[str]) -> None:
    """One Hydra multirun of lunar_exp.train over `axes` x seeds at a frame budget, without
    periodic checkpoints, one thread per job (joblib: two jobs at a time on 2 cores)."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "lunar_exp.train", "-m", *axes, f"seed={seeds}",
           f"algo.total_frames={frames}", "checkpoint.every=0", "threads=1",
           f"hydra/launcher={launcher}", f"hydra.sweep.dir={sweep_dir}", *overrides]
    if launcher == "joblib":
        cmd.append("hydra.launcher.n_jobs=2")
    subprocess.run(cmd, check=True, cwd=ROOT)
