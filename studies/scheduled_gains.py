"""How much of the gains oracle needs no foresight: the controller's gains scheduled on what
the first observation of an episode shows.

studies/oracle.py --family gains chose, for each of the first 64 envelope evaluation
episodes, the seven gains that land it softest, knowing the episode (mass, soil, rocks). A
policy knows only what it observes. Here a ridge regression maps features of each episode's
first observation (before any contact: nothing of the mass or the soil shows yet) to the
oracle's chosen gains (their points in the oracle's unit cube), fitted on those 64 episodes:

    u(o_0) = clip(u_bar + W z(o_0), 0, 1),   z: the FEATURES, standardized over the 64

and the scheduled law (ImpedancePolicy with each env's own gains) lands the 192 envelope
evaluation episodes 64..255 that the fit never saw, beside the tuned law and the fit's
intercept alone (u_bar: the oracle's mean point, one law for every episode: what a retune
toward the oracle's choices buys without scheduling). Read per episode against the tuned law
on the same episode (median ratio, 95 % bootstrap interval), as the oracle is.

Usage: python -m studies.scheduled_gains [--ridge 1.0] [--episodes 256] [--fit-episodes N]
       [--source PATH] [--out DIR]
Reads studies/results/oracle_gains.json (--source; --fit-episodes N: its first N episodes);
writes OUT/scheduled_gains.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.common import ROOT, tune_episodes, write_result
from lunar_exp.task.control import GAINS
from lunar_exp.task import observations as O
from lunar_exp.task.metrics import MARGIN, peak_summary
from studies.common import RESULTS, add_output_options
from studies.oracle import SEARCH, controller_cfg, from_gains, median_interval, to_gains

FEATURES = ("touchdown_speed", "tangential_speed", "clearance", "tilt_deg")


def features(obs: np.ndarray, gravity: float) -> np.ndarray:
    """First observations (B, D) -> FEATURES (B, 4): the normal speed the body will touch down
    with if it falls freely to the support plane (v_n^2 + 2 g_n c)^0.5, g_n = g cos(tilt); the
    tangential speed; the clearance; the support direction's tilt from the body's z (the slope
    for a level body)."""
    o = O.split(obs)
    v = o["velocity_nt"]
    c = o["clearance"][:, 0]
    cos_tilt = np.clip(o["support_dir"][:, 2], -1.0, 1.0)
    v_td = np.sqrt(v[:, 0] ** 2 + 2.0 * gravity * cos_tilt * np.clip(c, 0.0, None))
    return np.stack([v_td, np.linalg.norm(v[:, 1:], axis=-1), c,
                     np.degrees(np.arccos(cos_tilt))], -1)


def fit(z: np.ndarray, u: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray]:
    """Ridge regression of u (n, 7) on standardized z (n, F) -> (intercept (7,), W (7, F))."""
    u_bar = u.mean(0)
    w = np.linalg.solve(z.T @ z + ridge * np.eye(z.shape[1]), z.T @ (u - u_bar))
    return u_bar, w.T


def first_observations(cfg, n: int) -> np.ndarray:
    """The first observation of evaluation episodes 0..n-1 (seed 0), as the envs reset them."""
    from lunar_exp.envs.factory import make_env, scenario_randomization

    env = make_env(cfg, n, seed=0, randomization=scenario_randomization(cfg), purpose="eval")
    try:
        return env.reset()["observation"].numpy().astype(np.float64)
    finally:
        env.close()


def land(cfg, gains: dict, n: int) -> list[dict]:
    """Evaluation episodes 0..n-1 of the law with per-env gains (name -> (n,) values)."""
    from lunar_exp.rl.impedance import ImpedancePolicy

    return tune_episodes(cfg, ImpedancePolicy(cfg, gains), n, 0, purpose="eval")


def relative(path: Path) -> str:
    """path from the repository root where it lies inside it."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--ridge", type=float, default=1.0, help="ridge penalty on the standardized fit")
    p.add_argument("--episodes", type=int, default=256, help="evaluation episodes 0..N-1 landed")
    p.add_argument("--fit-episodes", type=int,
                   help="fit on the oracle's first N episodes (default: all of them)")
    p.add_argument("--source", type=Path, default=RESULTS / "oracle_gains.json",
                   help="the gains oracle's result (default: %(default)s)")
    add_output_options(p)
    args = p.parse_args(argv)
    oracle = json.loads(args.source.read_text())
    fitted = oracle["episodes"][:args.fit_episodes]
    n_fit = len(fitted)
    if args.episodes <= n_fit:
        raise SystemExit(f"--episodes {args.episodes}: must exceed the oracle's {n_fit} to leave "
                         "episodes the fit never saw")
    cfg = controller_cfg()
    x = features(first_observations(cfg, args.episodes), float(cfg.env.gravity))
    mu, sd = x[:n_fit].mean(0), x[:n_fit].std(0)
    z = (x - mu) / sd
    u = np.array([from_gains(e["gains"]) for e in fitted])
    u_bar, w = fit(z[:n_fit], u, args.ridge)
    n = args.episodes
    laws = {"tuned": {k: np.full(n, float(cfg.controller[k])) for k in GAINS},
            "oracle mean (one law)": to_gains(np.tile(u_bar, (n, 1))),
            "scheduled on o_0": to_gains(u_bar + z @ w.T)}
    eps = {name: land(cfg, g, n) for name, g in laws.items()}
    lim = cfg.task.limits
    held = slice(n_fit, n)
    peak = {k: np.array([e["peak_lin_acc"] for e in v]) for k, v in eps.items()}
    rows = {}
    for name in laws:
        ratio = peak[name][held] / peak["tuned"][held]
        rows[name] = {**peak_summary(eps[name][held], lim),
                      "in_sample_median_peak_lin": float(np.median(peak[name][:n_fit])),
                      "over_tuned": float(np.median(ratio)),
                      "over_tuned_ci95": median_interval(ratio),
                      "share_at_least_25pct_below": float(np.mean(ratio <= 1 - MARGIN))}
    names = list(SEARCH)
    result = {"setup": {"oracle": relative(args.source), "fitted_episodes": n_fit,
                        "held_out_episodes": [n_fit, n], "stream": "eval", "eval_seed": 0,
                        "ridge": args.ridge, "features": FEATURES,
                        "feature_mean": mu.tolist(), "feature_std": sd.tolist()},
              "intercept_gains": {k: float(v[0]) for k, v in to_gains(u_bar[None]).items()},
              "slopes_unit_per_std": {g: dict(zip(FEATURES, np.round(w[i], 4).tolist()))
                                      for i, g in enumerate(names)},
              "laws": rows}
    md = ["# Gains scheduled on the first observation (no foresight)", "",
          f"`python -m studies.scheduled_gains --ridge {args.ridge} --episodes {n}`: a ridge "
          f"fit of the gains oracle's choices on its {n_fit} episodes (features of each "
          f"episode's first observation: {', '.join(FEATURES)}), scored on envelope evaluation "
          f"episodes {n_fit}-{n - 1}, which the fit never saw; ratios per episode against the "
          "tuned law on the same episode.", "",
          "| law | success | median peak lin | <= 2.0 | median peak ang | <= 12 | per episode / tuned "
          "(95 % interval) | episodes >= 25 % below | in-sample median |",
          "|---|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        lo, hi = r["over_tuned_ci95"]
        md.append(f"| {name} | {r['success']:.2f} | {r['median_peak_lin']:.2f} | "
                  f"{r['lin_within']:.2f} | {r['median_peak_ang']:.2f} | {r['ang_within']:.2f} | "
                  f"{r['over_tuned']:.3f} ({lo:.3f}-{hi:.3f}) | "
                  f"{r['share_at_least_25pct_below']:.2f} | {r['in_sample_median_peak_lin']:.2f} |")
    md += ["", "Intercept (the oracle's mean point) as gains: " + ", ".join(
        f"{k} {v:.3f}" for k, v in result["intercept_gains"].items()), "",
        "Slopes (unit-cube change per standard deviation of each feature):", "",
        "| gain | " + " | ".join(FEATURES) + " |", "|---|" + "---|" * len(FEATURES)]
    for g, s in result["slopes_unit_per_std"].items():
        md.append(f"| {g} | " + " | ".join(f"{s[f]:+.3f}" for f in FEATURES) + " |")
    write_result("scheduled_gains", result, md, out=args.out, config=cfg)


if __name__ == "__main__":
    main()
