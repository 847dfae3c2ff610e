"""How low the controller's peak goes when a search tunes it for each episode alone.

The tuned controller (conf/controller) has one set of gains for the whole envelope. Here, for
each of the first --episodes episodes of the envelope (evaluation stream, seed 0: the
headline's episodes), a cross-entropy search picks, for that episode only, a point of one of
two families, scoring --population candidates at once on it (every env of a batch draws the
same episode: BatchedLandingEnv.share_stream):

* `gains`: the controller's seven gains (constant through the episode);
* `schedule`: the tuned controller plus a time-varying leg-length offset per leg, piecewise
  linear in the time since that env's first foot contact (KNOTS; the knot-0 value before it,
  zero from END on), +-OFFSET_RANGE per knot: what a policy that changes its action within the
  landing can add to the law, per leg (the downhill legs may reach further, a leg may give
  way at its touchdown and push later).

The result is an oracle of the family, which knows the episode (mass, touchdown velocity,
slope, rocks) before it starts: not a bound on every policy, but the least peak the family
reaches per episode, against which the single tuned law and the learned residual can be read.

Objective per candidate (lower is better), with the task's limits:
    peak_lin + 10 (1 - success) + max(0, peak_ang - ang_limit)
(m/s^2; a failed landing worth 10, angular peaks above the limit counted 1:1). Search: the
unit cube (gains: tune_impedance's BOUNDS with stiffness widened to [0.5, 4] and extension to
[-0.10, 0.10], where the tuned values sit at or near those bounds); generation 0's first
candidate is the tuned point (the tuned law) and every generation keeps the best so far, so
the oracle is never worse than the tuned law.

The episode peak is sensitive to tiny changes (pad contact switching), so a best of 256 is
partly luck. Two measures of it:
* control: as many candidates within --control-sigma (unit cube) of the tuned point, on the
  first --control-episodes episodes: what tiny changes alone buy;
* neighbourhoods: --neighbours candidates within --control-sigma of the oracle's point and as
  many of the tuned point, on every episode; the ratio of their median peaks is what the
  oracle's point buys once its own luck is averaged out.

Usage: python -m studies.oracle [--family gains|schedule] [--episodes 64]
       [--population 32] [--generations 8] [--workers 2] [--control-episodes 16]
       [--control-sigma 0.01] [--neighbours 32] [--checkpoint policies/residual_rollout32k.pt]
       [--out studies/results] [--runs runs]
Writes OUT/oracle_<family>.{json,md} (with their provenance); finished episodes are cached in
RUNS/oracle_<family>/episodes.json, so a stopped study resumes.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from experiments.common import executor, policy_episodes, policy_overrides, write_result
from experiments.tune_impedance import BOUNDS
from lunar_exp import jsonio
from lunar_exp.config import compose
from lunar_exp.evaluate import policy_config
from lunar_exp.task.control import GAINS
from lunar_exp.task.metrics import MARGIN, peak_summary
from studies.common import add_output_options

CONTROLLER = ["policy=impedance", "scenario=random", "threads=1"]   # the tuned law's config
SEARCH = {**BOUNDS, "stiffness_scale": (0.5, 4.0), "extension": (-0.10, 0.10)}
KNOTS = (0.0, 0.02, 0.04, 0.08, 0.12, 0.2, 0.3, 0.45, 0.7)   # s after the env's first contact
END = 1.0                     # s: the offset is back to zero from here on
OFFSET_RANGE = 0.06           # m: each knot's leg-length offset spans +-this


def controller_cfg():
    return policy_config(compose(CONTROLLER, config_name="evaluate"))


def to_gains(u: np.ndarray) -> dict:
    """(P, 7) points of the unit cube -> gain name -> (P,) values."""
    u = np.clip(u, 0.0, 1.0)
    return {k: lo + u[:, i] * (hi - lo) for i, (k, (lo, hi)) in enumerate(SEARCH.items())}


def from_gains(gains) -> np.ndarray:
    """Gain name -> value (a mapping holding GAINS) -> its point (7,) of the unit cube."""
    return np.array([(float(gains[k]) - lo) / (hi - lo) for k, (lo, hi) in SEARCH.items()])


def to_offsets(u: np.ndarray) -> np.ndarray:
    """(P, 4 x K) points of the unit cube (leg-major) -> leg-length offsets (P, 4, K), m."""
    return (np.clip(u, 0.0, 1.0) - 0.5).reshape(len(u), 4, len(KNOTS)) * 2 * OFFSET_RANGE


class Gains:
    """The controller's seven gains, one set for the whole episode."""

    def __init__(self, cfg):
        from lunar_exp.rl.impedance import ImpedancePolicy

        self.policy = ImpedancePolicy(cfg, cfg.controller)
        self.tuned = from_gains(cfg.controller)

    def set(self, u: np.ndarray) -> None:
        self.policy.set_gains(to_gains(u))

    @staticmethod
    def describe(u: np.ndarray) -> dict:
        return {"gains": {k: round(float(v[0]), 4) for k, v in to_gains(u[None]).items()}}

    @staticmethod
    def point(record: dict) -> np.ndarray:
        return from_gains(record["gains"])


class Schedule:
    """The tuned controller plus a time-varying leg-length offset per leg."""

    def __init__(self, cfg):
        from lunar_exp.rl.impedance import ImpedancePolicy
        from studies.schedule import ScheduledOffsets

        base = ImpedancePolicy(cfg, cfg.controller)
        self.policy = ScheduledOffsets(base, KNOTS, END, float(cfg.env.control_timestep))
        self.tuned = np.full(4 * len(KNOTS), 0.5)            # no offset: the tuned law

    def set(self, u: np.ndarray) -> None:
        self.policy.set_offsets(to_offsets(u))

    @staticmethod
    def describe(u: np.ndarray) -> dict:
        return {"offsets_mm": np.round(1e3 * to_offsets(u[None])[0], 2).tolist(),
                "u": np.round(u, 6).tolist()}

    @staticmethod
    def point(record: dict) -> np.ndarray:
        return np.array(record["u"])


FAMILIES = {"gains": Gains, "schedule": Schedule}


# The episode's drawn parameters the oracle's choices are read against (sim/episode.Episode).
DRAWN = ("total_mass", "vertical_velocity", "horizontal_velocity", "slope", "stiffness_modulus",
         "friction_angle", "protrusion_count", "initial_gap")


def drawn_parameters(cfg, n: int) -> dict:
    """DRAWN of evaluation episodes 0..n-1 (seed 0): each env's first episode is the first
    draw of its stream (sim/episode.start_episode) -> name -> (n,) values."""
    from lunar_exp.seeding import stream
    from lunar_exp.sim.episode import sample_episode

    eps = [sample_episode(cfg.randomization, cfg.env, stream(0, k, "eval")) for k in range(n)]
    return {d: np.array([getattr(e, d) for e in eps], float) for d in DRAWN}


def median_interval(x: np.ndarray, draws: int = 4000) -> list[float]:
    """A 95 % bootstrap interval of the median of x over episodes (a fixed resampling seed)."""
    rng = np.random.default_rng(0)
    meds = np.median(x[rng.integers(0, len(x), (draws, len(x)))], axis=1)
    return [float(v) for v in np.quantile(meds, [0.025, 0.975])]


def objective(episodes: list[dict], ang_limit: float) -> np.ndarray:
    lin = np.array([e["peak_lin_acc"] for e in episodes])
    ang = np.array([e["peak_ang_acc"] for e in episodes])
    ok = np.array([e["success"] for e in episodes], float)
    return lin + 10.0 * (1.0 - ok) + np.clip(ang - ang_limit, 0.0, None)


class EpisodeScorer:
    """Candidates of a family (P points of its unit cube) -> their episodes on one episode."""

    def __init__(self, family: str, population: int):
        import torch

        from lunar_exp.envs.factory import make_env, scenario_randomization

        torch.set_num_threads(1)
        self.cfg = cfg = controller_cfg()
        self.ang_limit = float(cfg.task.limits.ang_acc.limit)
        self.population = population
        self.env = make_env(cfg, population, seed=0, randomization=scenario_randomization(cfg),
                            purpose="eval")
        self.family = FAMILIES[family](cfg)
        self.tuned = self.family.tuned

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.env.close()

    def __call__(self, index: int, u: np.ndarray) -> list[dict]:
        from lunar_exp.rl.policies import evaluate_policy

        self.family.set(u)
        self.env.share_stream(0, index)
        return evaluate_policy(self.env, self.family.policy, self.population,
                               int(self.cfg.env.episode_steps))


def _peaks(e: dict) -> dict:
    return {k: float(e[k]) for k in ("peak_lin_acc", "peak_ang_acc", "success")}


def jitter(score: EpisodeScorer, index: int, centre: np.ndarray, n: int, sigma: float,
           rng) -> list[dict]:
    """Episode `index` under n candidates within `sigma` (unit-cube std) of `centre`."""
    eps = []
    while len(eps) < n:
        u = centre + sigma * rng.standard_normal((score.population, len(centre)))
        eps += score(index, np.clip(u, 0.0, 1.0))
    return eps[:n]


def jitter_episode(family: str, index: int, population: int, batches: int, sigma: float,
                   seed: int) -> dict:
    """The control: the best of population x batches candidates (the search's budget) within
    `sigma` of the tuned point on episode `index`: what a search gains from the peak's
    sensitivity to tiny changes (contact switching) rather than from a better point."""
    with EpisodeScorer(family, population) as score:
        eps = jitter(score, index, score.tuned, population * batches, sigma,
                     np.random.default_rng([seed, index, 1]))
    f = objective(eps, score.ang_limit)
    return {"index": index, "best": _peaks(eps[int(np.argmin(f))]),
            "spread_peak_lin": float(np.std([e["peak_lin_acc"] for e in eps]))}


def neighbourhood_episode(family: str, index: int, oracle: list, population: int, n: int,
                          sigma: float, seed: int) -> dict:
    """Median peaks of n candidates within `sigma` of the oracle's point and of the tuned one
    on episode `index`: each point's worth with its own luck averaged out."""
    rng = np.random.default_rng([seed, index, 2])
    out = {"index": index}
    with EpisodeScorer(family, population) as score:
        for name, centre in (("tuned", score.tuned), ("oracle", np.asarray(oracle))):
            eps = jitter(score, index, centre, n, sigma, rng)
            out[name] = {"median_peak_lin": float(np.median([e["peak_lin_acc"] for e in eps])),
                         "median_peak_ang": float(np.median([e["peak_ang_acc"] for e in eps])),
                         "success": float(np.mean([e["success"] for e in eps]))}
    return out


def search_episode(family: str, index: int, population: int, generations: int,
                   seed: int) -> dict:
    """The cross-entropy search on evaluation episode `index`."""
    rng = np.random.default_rng([seed, index])
    elite_n = max(2, population // 4)
    history = []
    with EpisodeScorer(family, population) as score:
        tuned = score.tuned
        mean, sigma = tuned.copy(), np.full(len(tuned), 0.25)
        best_u, best_f, best_ep, first_ep = tuned, np.inf, None, None
        for g in range(generations):
            u = np.clip(mean + sigma * rng.standard_normal((population, len(tuned))), 0.0, 1.0)
            u[0] = best_u                        # generation 0: the tuned point; then the best
            eps = score(index, u)
            f = objective(eps, score.ang_limit)
            if g == 0:
                first_ep = eps[0]
            i = int(np.argmin(f))
            if f[i] < best_f:
                best_u, best_f, best_ep = u[i].copy(), float(f[i]), eps[i]
            elite = u[np.argsort(f)[:elite_n]]
            mean = elite.mean(0)
            sigma = np.maximum(0.7 * elite.std(0) + 0.3 * sigma, 0.02)
            history.append(round(best_f, 4))
    return {"index": index, "tuned": _peaks(first_ep), "oracle": _peaks(best_ep),
            "objective_by_generation": history, **score.family.describe(best_u)}


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--family", choices=sorted(FAMILIES), default="gains")
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--population", type=int, default=32)
    p.add_argument("--generations", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0, help="the search's own random numbers")
    p.add_argument("--control-sigma", type=float, default=0.01,
                   help="the control's and the neighbourhoods' candidates: a point + this std "
                        "(unit cube)")
    p.add_argument("--control-episodes", type=int, default=16, help="0: no control")
    p.add_argument("--neighbours", type=int, default=32,
                   help="candidates per neighbourhood (0: none)")
    p.add_argument("--checkpoint", default="policies/residual_rollout32k.pt",
                   help="a learned policy scored on the same episodes ('': none)")
    add_output_options(p, runs=True)
    args = p.parse_args(argv)
    assert tuple(SEARCH) == GAINS
    family = args.family
    cache_file = args.runs / f"oracle_{family}" / "episodes.json"
    cache_file.parent.mkdir(parents=True, exist_ok=True)
    setup = {k: getattr(args, k) for k in ("population", "generations", "seed")}
    cache = (json.loads(cache_file.read_text()) if cache_file.is_file()
             else {"setup": setup, "episodes": {}})
    if cache["setup"] != setup:
        raise SystemExit(f"{cache_file}: made with {cache['setup']}, not {setup}; move it away")
    t0 = time.time()

    def run(fn, keys, store: dict, extra, describe) -> None:
        """fn(family, k, *extra(k)) for the episodes k in `keys` not in `store`, `workers` at
        a time, each result cached as it comes."""
        todo = [k for k in keys if str(k) not in store]
        with executor(args.workers) as pool:
            for fut in [pool.submit(fn, family, k, *extra(k)) for k in todo]:
                r = fut.result()
                store[str(r["index"])] = r
                cache_file.write_text(jsonio.dumps(cache, indent=1))
                print(f"{describe(r)} ({time.time() - t0:.0f} s)", flush=True)

    def sub(name: str) -> dict:
        """The cache's section `name`, made at this --control-sigma."""
        part = cache.setdefault(name, {"sigma": args.control_sigma, "episodes": {}})
        if part["sigma"] != args.control_sigma:
            raise SystemExit(f"{cache_file}: its {name} ran at sigma {part['sigma']}; move it away")
        return part["episodes"]

    n, n_c = args.episodes, args.control_episodes
    run(search_episode, range(n), cache["episodes"],
        lambda k: (args.population, args.generations, args.seed),
        lambda r: f"episode {r['index']}: tuned {r['tuned']['peak_lin_acc']:.2f} -> oracle "
                  f"{r['oracle']['peak_lin_acc']:.2f}")
    eps = [cache["episodes"][str(k)] for k in range(n)]
    control = sub("control")
    run(jitter_episode, range(n_c), control,
        lambda k: (args.population, args.generations, args.control_sigma, args.seed),
        lambda r: f"control episode {r['index']}: best {r['best']['peak_lin_acc']:.2f}")
    point = FAMILIES[family].point
    hoods = sub("neighbourhoods")
    if args.neighbours:
        run(neighbourhood_episode, range(n), hoods,
            lambda k: (point(eps[k]).tolist(), args.population, args.neighbours,
                       args.control_sigma, args.seed),
            lambda r: f"neighbourhoods episode {r['index']}: tuned "
                      f"{r['tuned']['median_peak_lin']:.2f}, oracle {r['oracle']['median_peak_lin']:.2f}")

    # The same episodes, plainly: the tuned law (a check of the shared-stream search), the
    # nominal posture and the learned policy.
    cfg = controller_cfg()
    plain = {"impedance": policy_episodes(CONTROLLER, n, 0, "eval")}
    plain["nominal"] = policy_episodes(["policy=nominal", "threads=1"], n, 0, "eval")
    if args.checkpoint:
        plain["learned"] = policy_episodes(policy_overrides(args.checkpoint), n, 0, "eval")
    # the search holds its gains in float32, the plain law in float64: peaks agree to ~1e-4
    mismatch = [e["index"] for e, q in zip(eps, plain["impedance"])
                if abs(e["tuned"]["peak_lin_acc"] - q["peak_lin_acc"]) > 1e-3]
    if mismatch:
        raise SystemExit(f"the search's tuned row differs from the plain evaluation on episodes {mismatch}")

    lim = cfg.task.limits
    sets = {"oracle": [e["oracle"] for e in eps], **plain}      # name -> its episodes
    lin = {k: np.array([e["peak_lin_acc"] for e in v]) for k, v in sets.items()}
    summary = {k: peak_summary(v, lim) for k, v in sets.items()}
    ratio = lin["oracle"] / lin["impedance"]
    ctrl = np.array([control[str(k)]["best"]["peak_lin_acc"] for k in range(n_c)])
    control_summary = {
        "episodes": n_c, "sigma": args.control_sigma,
        "median_over_tuned": float(np.median(ctrl / lin["impedance"][:n_c])) if n_c else None,
        "oracle_median_over_tuned": float(np.median(ratio[:n_c])) if n_c else None,
        "median_spread_peak_lin": float(np.median([control[str(k)]["spread_peak_lin"]
                                                   for k in range(n_c)])) if n_c else None}
    hood_summary = None
    if args.neighbours:
        h = [hoods[str(k)] for k in range(n)]
        med = {k: np.array([r[k]["median_peak_lin"] for r in h]) for k in ("tuned", "oracle")}
        hood_summary = {"neighbours": args.neighbours, "sigma": args.control_sigma,
                        "median_peak_lin": {k: float(np.median(v)) for k, v in med.items()},
                        "lin_within": {k: float(np.mean(v <= lim.lin_acc.limit))
                                       for k, v in med.items()},
                        "success": {k: float(np.mean([r[k]["success"] for r in h]))
                                    for k in med},
                        "oracle_over_tuned": float(np.median(med["oracle"] / med["tuned"])),
                        "oracle_over_tuned_ci95": median_interval(med["oracle"] / med["tuned"]),
                        "share_at_least_25pct_below":
                            float(np.mean(med["oracle"] / med["tuned"] <= 1 - MARGIN))}
    # What the oracle's choices follow: Spearman rank correlations, over the episodes, of its
    # per-episode gain (and, for the gains family, of each gain it chose) with the drawn
    # parameters; |rho| above ~1.96 / sqrt(n - 1) is p < 0.05 (0.35 at 32 episodes).
    from scipy.stats import spearmanr

    chosen = {}
    if hood_summary:
        chosen["oracle / tuned (neighbourhoods)"] = med["oracle"] / med["tuned"]
    if family == "gains":
        chosen.update({g: np.array([e["gains"][g] for e in eps]) for g in GAINS})
    drawn = drawn_parameters(cfg, n)
    follows = {y: {d: float(spearmanr(v, x)[0]) for d, x in drawn.items()}
               for y, v in chosen.items()} if n > 2 else {}     # a rank needs a few episodes
    result = {"setup": {**setup, "family": family, "episodes": n, "stream": "eval",
                        "eval_seed": 0, "checkpoint": args.checkpoint,
                        **({"search_bounds": SEARCH} if family == "gains" else
                           {"knots_s": KNOTS, "end_s": END, "offset_range_m": OFFSET_RANGE})},
              "summary": summary,
              "oracle_over_tuned": {"median": float(np.median(ratio)),
                                    "share_at_least_25pct_below": float(np.mean(ratio <= 1 - MARGIN))},
              "control": control_summary, "neighbourhoods": hood_summary, "episodes": eps,
              "control_episodes": [control[str(k)] for k in range(n_c)],
              "neighbourhood_episodes": [hoods[str(k)] for k in range(n)] if args.neighbours else [],
              "follows": follows}
    what = {"gains": "gains chosen per episode",
            "schedule": "leg-length schedules chosen per episode on top of the tuned law"}[family]
    md = [f"# The controller's oracle: {what} ({n} envelope evaluation episodes; "
          f"{args.population} x {args.generations} candidates each)\n",
          "| policy | success | median peak lin (m/s^2) | peak lin <= 2.0 | median peak ang | peak ang <= 12 |",
          "|---|---|---|---|---|---|"]
    for k, s in summary.items():
        md.append(f"| {k} | {s['success']:.2f} | {s['median_peak_lin']:.2f} | {s['lin_within']:.2f} "
                  f"| {s['median_peak_ang']:.2f} | {s['ang_within']:.2f} |")
    md.append(f"\nOracle / tuned peak per episode: median {np.median(ratio):.2f}; "
              f"{np.mean(ratio <= 1 - MARGIN):.2f} of episodes at least 25 % below the tuned law.")
    if n_c:
        md.append(f"\nControl (first {n_c} episodes, the same budget of candidates within "
                  f"{args.control_sigma} of the tuned point in the unit cube): best / tuned median "
                  f"{control_summary['median_over_tuned']:.2f}, against the oracle's "
                  f"{control_summary['oracle_median_over_tuned']:.2f} on those episodes; the "
                  f"peak's spread among the near-identical candidates: median "
                  f"{control_summary['median_spread_peak_lin']:.2f} m/s^2.")
    if hood_summary:
        hs = hood_summary
        md.append(f"\nNeighbourhoods (every episode, {args.neighbours} candidates within "
                  f"{args.control_sigma} of each point): median peak tuned "
                  f"{hs['median_peak_lin']['tuned']:.2f}, oracle {hs['median_peak_lin']['oracle']:.2f}; "
                  f"oracle / tuned per episode: median {hs['oracle_over_tuned']:.2f} "
                  f"(95 % bootstrap interval {hs['oracle_over_tuned_ci95'][0]:.2f}-"
                  f"{hs['oracle_over_tuned_ci95'][1]:.2f}), "
                  f"{hs['share_at_least_25pct_below']:.2f} of episodes at least 25 % below.")
    if follows:
        md += ["\nWhat the oracle's choices follow: Spearman rank correlation over the episodes "
               f"with the episode's drawn parameters (|rho| > {1.96 / np.sqrt(n - 1):.2f}: "
               f"p < 0.05 at {n} episodes).\n",
               "| per episode | " + " | ".join(DRAWN) + " |", "|---|" + "---|" * len(DRAWN)]
        md += [f"| {y} | " + " | ".join(f"{r[d]:+.2f}" for d in DRAWN) + " |"
               for y, r in follows.items()]
    write_result(f"oracle_{family}", result, md, out=args.out, config=cfg)


if __name__ == "__main__":
    main()
