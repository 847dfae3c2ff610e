"""Shared by the experiment and study scripts: where results go and how they are written
(with their provenance, lunar_exp.results), policies by name, episodes of a policy, searches,
sweeps, worker pools."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from lunar_exp.config import compose

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def write_result(name: str, result: dict, md: list[str] | str, out: Path | str = RESULTS,
                 config=None, command=None, status: str = "current") -> None:
    """OUT/NAME.json (the data) and OUT/NAME.md (its table, also printed), each with its
    provenance (lunar_exp.results: the command line, revision, date, config hash, status)."""
    from lunar_exp.results import provenance, write_json, write_markdown

    out = Path(out)
    prov = provenance(command, config, status)
    text = md if isinstance(md, str) else "\n".join(md) + "\n"
    write_json(out / f"{name}.json", result, prov)
    write_markdown(out / f"{name}.md", text, prov)
    print(text)


def write_json_result(path: Path | str, result: dict, config=None, command=None,
                      status: str = "current") -> Path:
    """A JSON-only result (no Markdown beside it) with its provenance."""
    from lunar_exp.results import provenance, write_json

    return write_json(path, result, provenance(command, config, status))


def add_provenance(paths, config=None, command=None, status: str = "current") -> None:
    """Record provenance in results another writer made (lunar_exp.report's report.json and
    report.md): JSON under its "provenance" key, Markdown as its first block."""
    import json

    from lunar_exp.results import provenance, write_json, write_markdown

    prov = provenance(command, config, status)
    for p in map(Path, paths):
        if p.suffix == ".json":
            write_json(p, json.loads(p.read_text()), prov)
        elif p.suffix == ".md":
            write_markdown(p, p.read_text(), prov)


def executor(workers: int):
    """A pool of `workers` spawned processes, or with workers <= 1 one that runs each task
    in this process when it is submitted (same submit / result / context-manager use)."""
    from concurrent.futures import Future, ProcessPoolExecutor
    from multiprocessing import get_context

    if workers > 1:
        return ProcessPoolExecutor(workers, mp_context=get_context("spawn"))

    class InProcess:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

        def shutdown(self, wait=True, cancel_futures=False):
            return None

        def submit(self, fn, *args, **kwargs):
            f = Future()
            try:
                f.set_result(fn(*args, **kwargs))
            except Exception as e:  # noqa: BLE001 - handed to the caller by result()
                f.set_exception(e)
            return f

    return InProcess()


def train_command(run_dir: Path) -> str:
    """The command line that trained run_dir, from Hydra's record of its overrides."""
    from omegaconf import OmegaConf

    f = run_dir / ".hydra" / "overrides.yaml"
    overrides = OmegaConf.load(f) if f.is_file() else []
    shown = [o for o in overrides if not str(o).startswith("hydra.")]
    return " ".join(["python -m lunar_exp.train", *map(str, shown)])


def this_checkout() -> None:
    """A study trains with `python -m lunar_exp.train` run in ROOT (that checkout's code) and
    scores in this process: both must be one checkout's lunar_exp (an editable install of
    another clone or worktree would score with its code, and break when its files change)."""
    import lunar_exp

    src = Path(lunar_exp.__file__).resolve().parent.parent
    if src != ROOT:
        raise SystemExit(f"lunar_exp is imported from {src}, not from this checkout {ROOT}: "
                         f"run with PYTHONPATH={ROOT}")


def policies(checkpoint: str | None) -> dict:
    """name -> policy module: always the nominal posture, plus a checkpoint when given."""
    from lunar_exp.evaluate import load_policy

    out = {"nominal": load_policy(compose(["policy=nominal"], config_name="evaluate"))[0]}
    if checkpoint:
        out["learned"] = load_policy(compose(policy_overrides(checkpoint),
                                             config_name="evaluate"))[0]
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
    """Evaluate-config overrides selecting `which`: a baseline name, or a checkpoint path with
    the action mapping it was trained with (rl.checkpoint.with_meaning: its controller gains
    after a retune)."""
    from lunar_exp.evaluate import BASELINES
    from lunar_exp.rl.checkpoint import with_meaning

    return [f"policy={which}"] if which in BASELINES else with_meaning(
        ["policy=checkpoint", f"checkpoint={which}"])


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
