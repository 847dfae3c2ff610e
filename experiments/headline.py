"""The headline result: the residual policy of the default command, trained
over independent seeds, against the nominal posture, the classical impedance controller and
the end-to-end variant, on the same fixed episodes.

Trains `python -m lunar_exp.train seed=S [variant=end_to_end]` into runs/headline/<variant>_s<S>
(skipped where checkpoints/final.pt exists: the study resumes), scores every run's best.pt
(chosen by the run on validation episodes; --checkpoint final: final.pt) and both baselines
on 256 episodes of the randomized envelope and 64 of each of tc1-tc3 (evaluation stream
seed 0: the same episodes for every policy), and writes
benchmarks/results/headline.{json,md,png} (JSON and Markdown with their provenance,
lunar_exp.results): per scenario the success rate, the median and the share within the limits
of the episode peaks, mean +- std over seeds, and the checks against the targets.

With --ship NAME, the default variant's best seed (lowest median envelope peak among those that
land at least MIN_SUCCESS of the episodes) goes to policies/NAME.pt as a policy checkpoint
(no optimizer state).

Usage: python -m experiments.headline [--seeds 0,1,2] [--variants default,end_to_end]
       [--parallel 2] [--train-only | --no-train] [--ship NAME] [--name headline]
       [--checkpoint best|final] [--out DIR] [extra train overrides ...]
--name keeps a variation of the study apart (e.g. `--name frames_1200k algo.total_frames=1200000`):
its runs go to runs/<name>, its results to benchmarks/results/<name>.{json,md,png} (--out: another
folder). The current headline, which the README's table is generated from
(`python -m lunar_exp.results --readme`), is lunar_exp.results.HEADLINE.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from experiments.common import ROOT, this_checkout, train_command  # noqa: E402
from lunar_exp.config import compose  # noqa: E402
from lunar_exp.evaluate import evaluate  # noqa: E402
from lunar_exp.report import baseline_rows  # noqa: E402
from lunar_exp.task.metrics import MARGIN, peak_summary  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
RUNS = ROOT / "runs" / "headline"
SCENARIOS = {"random": 256, "tc1": 64, "tc2": 64, "tc3": 64}
BASELINES = ("nominal", "impedance")
MIN_SUCCESS = 0.95       # the success target


def run_dir(variant: str, seed: int) -> Path:
    return RUNS / f"{variant}_s{seed}"


def variant_overrides(variant: str) -> list[str]:
    """What selects a variant, in training and evaluation (a checkpoint is refused under
    another action mapping): default, the default command; an ablation of conf/variant
    (end_to_end, world_frame, no_dr); else a reward of conf/reward."""
    if variant == "default":
        return []
    group = "variant" if (ROOT / "conf" / "variant" / f"{variant}.yaml").is_file() else "reward"
    return [f"{group}={variant}"]


def train_all(jobs: list[tuple[str, int]], extra: list[str], parallel: int) -> None:
    """Train each (variant, seed) that has no final checkpoint, `parallel` at a time (with
    2: one thread each, the two cores' throughput; each run's own time is what it reports)."""
    todo = []
    for variant, seed in jobs:
        d = run_dir(variant, seed)
        if (d / "checkpoints" / "final.pt").is_file():
            continue
        if d.exists():      # an interrupted run: never overwritten
            raise SystemExit(f"{d}: an unfinished run; continue it (python -m lunar_exp.train "
                             f"resume={d / 'checkpoints' / 'last.pt'}) or move it away")
        over = [f"seed={seed}", *variant_overrides(variant), *extra]
        if parallel > 1:
            over.append("threads=1")
        todo.append((d, over))
    running = []
    while todo or running:
        while todo and len(running) < parallel:
            d, over = todo.pop(0)
            d.parent.mkdir(parents=True, exist_ok=True)
            log = open(d.parent / f"{d.name}.log", "w")
            running.append((d, log, subprocess.Popen(
                [sys.executable, "-m", "lunar_exp.train", *over, f"hydra.run.dir={d}"],
                stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)))
        while not any(p.poll() is not None for _, _, p in running):
            time.sleep(5)
        d, log, proc = next(r for r in running if r[2].poll() is not None)
        running.remove((d, log, proc))
        log.close()
        if proc.returncode:
            for _, other_log, other in running:     # stop the rest: a failed study is rerun
                other.terminate()
                other.wait()
                other_log.close()
            raise SystemExit(f"{d}: training exited with {proc.returncode} (log: {log.name}); "
                             "runs stopped with it are unfinished: move them away to rerun")


CHOSEN = (": each run's best.pt, by its periodic evaluation's return on validation episodes, "
          "never these")


def scored_checkpoint(run: Path, which: str) -> Path:
    """The run's checkpoint the study scores: final.pt, or best.pt where the run chose it on
    validation episodes (a run from before eval.stream chose it on evaluation episodes)."""
    from omegaconf import OmegaConf

    from lunar_exp.envs.factory import periodic_stream

    if which == "best" and periodic_stream(OmegaConf.load(run / "config.yaml")) != "tune":
        raise SystemExit(f"{run}: its best.pt was chosen on evaluation episodes "
                         "(eval.stream=eval); score it with --checkpoint final")
    return run / "checkpoints" / f"{which}.pt"


def eval_dir(name: str, scenario: str, over: list[str]) -> Path:
    """The cache of one evaluation, named by what selects it (another checkpoint or override:
    another dir, never a stale result)."""
    import hashlib

    key = hashlib.sha256(json.dumps([scenario, *over]).encode()).hexdigest()[:8]
    return RUNS / "evals" / f"{name}_{scenario}_{key}"


def score(scenario: str, over: list[str], d: Path) -> None:
    """Write eval.json of one policy on one scenario into d (the cache dir of its selection)."""
    cfg = compose([*over, f"scenario={scenario}", f"episodes={SCENARIOS[scenario]}", "seed=0",
                   "media=false"], config_name="evaluate")
    evaluate(cfg, d)


def score_all(overrides: dict, parallel: int) -> dict:
    """name -> scenario -> eval.json, each evaluated once, `parallel` processes at a time."""
    from concurrent.futures import ProcessPoolExecutor

    import multiprocessing

    todo = [(n, sc, over) for n, over in overrides.items() for sc in SCENARIOS
            if not (eval_dir(n, sc, over) / "eval.json").is_file()]
    threads = ["threads=1"] if parallel > 1 else []
    pool = ProcessPoolExecutor(max_workers=max(1, parallel),
                               mp_context=multiprocessing.get_context("spawn"))
    try:
        for f in [pool.submit(score, sc, [*over, *threads], eval_dir(n, sc, over))
                  for n, sc, over in todo]:
            f.result()
    finally:
        pool.shutdown(cancel_futures=True)
    return {n: {sc: json.loads((eval_dir(n, sc, over) / "eval.json").read_text())
                for sc in SCENARIOS} for n, over in overrides.items()}


def checks(s: dict, baselines: dict) -> dict:
    """The targets' must-shows for one seed on one scenario."""
    ref = min(b["median_peak_lin"] for b in baselines.values())
    return {f"success >= {MIN_SUCCESS}": s["success"] >= MIN_SUCCESS,
            "peak lin <= limit in >= 95 %": s["lin_within"] >= 0.95,
            "peak ang <= limit in >= 99 %": s["ang_within"] >= 0.99,
            f"median peak lin >= {MARGIN:.0%} below both baselines":
                s["median_peak_lin"] <= (1 - MARGIN) * ref}


def curves(variants: dict, baselines: dict, png: Path, lim) -> None:
    """Periodic evaluation (its fixed episodes) against wall-clock training time; the
    baselines' values on those same episodes as lines."""
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    for variant, seeds in variants.items():
        for seed, d in seeds.items():
            rows = [json.loads(line) for line in open(d / "metrics.jsonl")]
            ev = [r for r in rows if r.get("eval/success_rate") is not None and "wall_time_s" in r]
            t = [r["wall_time_s"] / 60 for r in ev]
            ax[0].plot(t, [r["eval/success_rate"] for r in ev], "o-", ms=3, label=f"{variant} seed {seed}")
            ax[1].plot(t, [r["eval/peak_lin_acc"] for r in ev], "o-", ms=3, label=f"{variant} seed {seed}")
    for (name, b), style in zip(baselines.items(), ("--", ":")):
        ax[0].axhline(b["success"], color="k", ls=style, lw=1, label=name)
        ax[1].axhline(b["mean_peak_lin"], color="k", ls=style, lw=1, label=name)
    ax[1].axhline(lim.lin_acc.limit, color="r", lw=0.8, label="limit")
    ax[0].set_title("success rate (periodic evaluation)")
    ax[1].set_title("mean episode-peak linear acc (m/s^2)")
    for a in ax:
        a.set_xlabel("training wall-clock (min, 2 CPU cores)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv=None):
    this_checkout()
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--variants", default="default,end_to_end")
    p.add_argument("--train-only", action="store_true")
    p.add_argument("--no-train", action="store_true", help="score the runs that finished")
    p.add_argument("--parallel", type=int, default=2, help="training runs (and evaluations) at a time")
    p.add_argument("--ship", metavar="NAME", help="copy the best default seed to policies/NAME.pt")
    p.add_argument("--name", default="headline", help="runs/<name>, benchmarks/results/<name>.*")
    p.add_argument("--checkpoint", choices=("best", "final"), default="best",
                   help="which checkpoint of each run is scored and shipped: best.pt (chosen by "
                        "the run on validation episodes) or final.pt")
    p.add_argument("--out", type=Path, default=OUT, help="results folder (default: %(default)s)")
    p.add_argument("extra", nargs="*", help="more train overrides (all runs)")
    args = p.parse_args(argv)
    out_dir = args.out
    global RUNS     # run_dir and eval_dir read it: one study per process
    RUNS = ROOT / "runs" / args.name
    seeds = [int(s) for s in args.seeds.split(",")]
    variants = args.variants.split(",")
    if args.ship and (ROOT / "policies" / f"{args.ship}.pt").exists():    # before any work
        raise SystemExit(f"--ship {args.ship}: policies/{args.ship}.pt exists; move it away "
                         "(it is in git) or ship under another name")
    if not args.no_train:
        train_all([(v, s) for v in variants for s in seeds], args.extra, args.parallel)
    if args.train_only:
        return
    runs = {v: {s: run_dir(v, s) for s in seeds if (run_dir(v, s) / "checkpoints" / "final.pt").is_file()}
            for v in variants}
    cfg = compose([], config_name="evaluate")
    lim = cfg.task.limits
    # Every policy's eval.json on every scenario, read once: name -> scenario -> result.
    overrides = {b: [f"policy={b}"] for b in BASELINES}
    # the training overrides that change what a checkpoint means apply to its evaluation too
    from lunar_exp.rl.checkpoint import is_meaning_key
    meaning = [o for o in args.extra if is_meaning_key(o.split("=")[0])]
    for variant, seeds_dirs in runs.items():
        for s, d in seeds_dirs.items():
            overrides[f"{variant}_s{s}"] = ["policy=checkpoint", *variant_overrides(variant),
                                            *meaning, f"checkpoint={scored_checkpoint(d, args.checkpoint)}"]
    evals = score_all(overrides, args.parallel)
    result = {"question": "The learned residual against the nominal posture and the classical "
                          "controller, on the same fixed episodes",
              "checkpoint": args.checkpoint,
              "scenarios": SCENARIOS, "runs": {}, "baselines": {}, "learned": {}}
    for scenario in SCENARIOS:
        base = {b: peak_summary(evals[b][scenario]["episodes"], lim) for b in BASELINES}
        result["baselines"][scenario] = base
        for variant, seeds_dirs in runs.items():
            per_seed = {s: peak_summary(evals[f"{variant}_s{s}"][scenario]["episodes"], lim)
                        for s in seeds_dirs}
            result["learned"].setdefault(variant, {})[scenario] = {
                s: {**v, "checks": checks(v, base)} for s, v in per_seed.items()}
    for variant, seeds_dirs in runs.items():
        for s, d in seeds_dirs.items():
            summary = json.loads((d / "summary.json").read_text())
            result["runs"][f"{variant}_s{s}"] = {
                "command": train_command(d), "frames": summary["frames"],
                "wall_time_min": round(summary["wall_time_s"] / 60, 1)}
    # the baselines on the periodic evaluation's own episodes (validation ones), for the curves
    first_run = next(d for seeds_dirs in runs.values() for d in seeds_dirs.values())
    _, periodic = baseline_rows([{"dir": first_run}], BASELINES)
    curve_base = {b: {"success": periodic[f"baseline: {b}"]["eval/success_rate"]["mean"],
                      "mean_peak_lin": periodic[f"baseline: {b}"]["eval/peak_lin_acc"]["mean"]}
                  for b in BASELINES}
    out_dir.mkdir(parents=True, exist_ok=True)
    curves(runs, curve_base, out_dir / f"{args.name}.png", lim)

    from lunar_exp.results import (command_line, provenance, render_headline, write_json,
                                   write_markdown)

    table = render_headline(result).splitlines()    # the README's table reads the same
    # The reward budget on the envelope: each term's mean sum per episode, per policy.
    policies = {name.replace("_s", " s"): e["random"]["summary"] for name, e in evals.items()}
    terms = sorted(k for k in next(iter(policies.values())) if k.startswith("terms/"))
    budget = ["| reward term (per episode) | " + " | ".join(policies) + " |",
              "|---" * (len(policies) + 1) + "|"]
    for t in [*terms, "return"]:
        budget.append(f"| {t.removeprefix('terms/')} | " + " | ".join(
            f"{p[t]:.1f}" for p in policies.values()) + " |")
    result["budget_random"] = {name: {t: p[t] for t in [*terms, "return"]} for name, p in policies.items()}
    verdicts = []
    for variant, per in result["learned"].items():
        for scenario, by_seed in per.items():
            for s, v in by_seed.items():
                failed = [k for k, ok in v["checks"].items() if not ok]
                verdicts.append(f"* {variant} seed {s}, {scenario}: "
                                + ("all checks pass" if not failed else "fails " + "; ".join(failed)))
    training = [f"* `{k}`: `{v['command']}`, {v['frames']} frames, {v['wall_time_min']} min"
                for k, v in result["runs"].items()]
    command = command_line(None if argv is None else [__file__, *argv])
    md = ("# Headline: the learned residual against the nominal posture and the classical "
          f"controller\n\n`{command}` (all numbers "
          "below come from it). "
          "Every policy is scored on the same episodes (evaluation stream seed 0): 256 of the "
          "randomized envelope, 64 of each test condition. Learned rows: mean ± std over "
          f"seeds ({args.checkpoint} checkpoints{CHOSEN if args.checkpoint == 'best' else ''}); "
          "shares are of episodes. `default`: the default command, "
          "the residual policy on the default base (`task.action.base`, "
          f"{cfg.task.action.base}); `end_to_end`: `variant=end_to_end` (joint targets over the "
          "whole range, no base).\n\n" + "\n".join(table)
          + "\n\n## Checks against the targets, per seed\n\n" + "\n".join(verdicts)
          + "\n\n## Reward budget on the envelope (mean per-episode sum of each term)\n\n"
          + "\n".join(budget)
          + "\n\n## Training\n\n" + "\n".join(training)
          + f"\n\n![periodic evaluation against wall-clock]({args.name}.png)\n")
    if args.ship and result["learned"].get("default", {}).get("random"):
        from lunar_exp.rl.checkpoint import policy_only

        env = result["learned"]["default"]["random"]
        landing = [s for s in env if env[s]["success"] >= MIN_SUCCESS] or list(env)
        best = min(landing, key=lambda s: env[s]["median_peak_lin"])
        shipped = policy_only(scored_checkpoint(runs["default"][best], args.checkpoint),
                              ROOT / "policies" / f"{args.ship}.pt")
        result["shipped"] = {"path": str(shipped.relative_to(ROOT)), "seed": best}
        md += (f"\nShipped: `{shipped.relative_to(ROOT)}` (seed {best}); "
               f"`python -m lunar_exp.evaluate checkpoint={shipped.relative_to(ROOT)} "
               "scenario=tc3 episodes=64` reproduces its tc3 row.\n")
    prov = provenance(command, config=compose(list(args.extra)))   # the training config
    write_json(out_dir / f"{args.name}.json", result, prov, indent=2)
    write_markdown(out_dir / f"{args.name}.md", md, prov)
    print(md)


if __name__ == "__main__":
    main()
