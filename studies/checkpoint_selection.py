"""Which checkpoint of a run to keep: the final one, or one chosen on validation episodes.

Scores every periodic checkpoint of each run (checkpoints/iter_*.pt and final.pt) on --val
validation episodes of the randomized envelope (the "tune" stream, seed 0: the episodes the
controller's gains were tuned on, never scored by lunar_exp.evaluate), picks one per run by
each rule, and scores the picks on the --test evaluation episodes the headline uses (stream
"eval", seed 0), with the nominal posture and the controller on both sets.

Rules: final (the last checkpoint); best_return (highest mean return on validation, the
objective PPO optimizes); least_peak (lowest median episode-peak linear acceleration among
the checkpoints with validation success >= --min-success; the highest success if none).

Usage: python -m studies.checkpoint_selection RUN_DIR [RUN_DIR ...] [--val 64]
       [--test 256] [--name checkpoint_selection] [--out DIR]
Writes studies/results/<name>.{json,md} (with their provenance); each checkpoint's scores are
cached in <run>/selection_cache.json, so a stopped study resumes.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.common import ROOT, policy_episodes, policy_overrides, write_result
from lunar_exp import jsonio
from studies.common import add_output_options

RULES = ("final", "best_return", "least_peak")


def score(episodes: list[dict]) -> dict:
    lin = np.array([e["peak_lin_acc"] for e in episodes])
    return {"episodes": len(episodes), "success": float(np.mean([e["success"] for e in episodes])),
            "return": float(np.mean([e["return"] for e in episodes])),
            "median_peak_lin": float(np.median(lin)),
            "median_peak_ang": float(np.median([e["peak_ang_acc"] for e in episodes]))}


def scored(cache: dict, key: str, which: str, n: int, purpose: str) -> dict:
    """Score `which` (a checkpoint path or a baseline name) on n episodes of `purpose`, once."""
    tag = f"{key}|{purpose}|{n}"
    if tag not in cache:
        cache[tag] = score(policy_episodes(policy_overrides(which), n, seed=0, purpose=purpose))
    return cache[tag]


def pick(val: dict, rule: str, min_success: float) -> str:
    """val: checkpoint name -> validation score (in training order) -> the name `rule` keeps."""
    names = list(val)
    if rule == "final":
        return names[-1]
    if rule == "best_return":
        return max(names, key=lambda k: val[k]["return"])
    ok = [k for k in names if val[k]["success"] >= min_success]
    if not ok:
        top = max(val[k]["success"] for k in names)
        ok = [k for k in names if val[k]["success"] == top]
    return min(ok, key=lambda k: val[k]["median_peak_lin"])


def checkpoints(run: Path) -> list[Path]:
    """The run's checkpoints in training order, final last."""
    d = run / "checkpoints"
    final = d / "final.pt"
    if not final.is_file():
        raise SystemExit(f"{run}: no checkpoints/final.pt (an unfinished run)")
    return sorted(d.glob("iter_*.pt")) + [final]


def mean_std(values) -> str:
    v = np.asarray(values, float)
    return f"{v.mean():.3f} ± {v.std(ddof=1):.3f}" if len(v) > 1 else f"{v[0]:.3f}"


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--val", type=int, default=64, help="validation episodes per checkpoint")
    p.add_argument("--test", type=int, default=256, help="evaluation episodes per pick")
    p.add_argument("--min-success", type=float, default=0.95)
    p.add_argument("--name", default="checkpoint_selection")
    add_output_options(p)
    args = p.parse_args(argv)
    result = {"val_episodes": args.val, "test_episodes": args.test, "rules": list(RULES),
              "min_success": args.min_success, "baselines": {}, "runs": {}}
    base_cache: dict = {}
    for b in ("nominal", "impedance"):
        result["baselines"][b] = {s: scored(base_cache, b, b, n, s)
                                  for s, n in (("tune", args.val), ("eval", args.test))}
    for run in args.runs:
        cache_file = run / "selection_cache.json"
        cache = json.loads(cache_file.read_text()) if cache_file.is_file() else {}
        val = {}
        for ck in checkpoints(run):
            val[ck.stem] = scored(cache, ck.stem, str(ck), args.val, "tune")
            cache_file.write_text(jsonio.dumps(cache, indent=1))
            print(f"{run.name} {ck.stem}: validation {val[ck.stem]}", flush=True)
        picks = {r: pick(val, r, args.min_success) for r in RULES}
        test = {}
        for name in dict.fromkeys(picks.values()):
            test[name] = scored(cache, name, str(run / "checkpoints" / f"{name}.pt"), args.test, "eval")
            cache_file.write_text(jsonio.dumps(cache, indent=1))
        rel = run.absolute().relative_to(ROOT) if run.absolute().is_relative_to(ROOT) else run
        result["runs"][str(rel)] = {"validation": val, "picks": picks, "test": test}

    md = [f"# Checkpoint selection ({len(args.runs)} runs; validation: {args.val} tune-stream "
          f"episodes; test: {args.test} evaluation episodes, the headline's)\n",
          "| rule | test success | test median peak lin (m/s^2) | test median peak ang | picks |",
          "|---|---|---|---|---|"]
    for r in RULES:
        rows = [v["test"][v["picks"][r]] for v in result["runs"].values()]
        md.append(f"| {r} | {mean_std([x['success'] for x in rows])} | "
                  f"{mean_std([x['median_peak_lin'] for x in rows])} | "
                  f"{mean_std([x['median_peak_ang'] for x in rows])} | "
                  + ", ".join(v["picks"][r] for v in result["runs"].values()) + " |")
    for b, s in result["baselines"].items():
        t = s["eval"]
        md.append(f"| baseline: {b} | {t['success']:.3f} | {t['median_peak_lin']:.3f} | "
                  f"{t['median_peak_ang']:.3f} | - |")
    md += ["", "Validation curves (success / median peak lin / return):", "",
           "| run | " + " | ".join(next(iter(result["runs"].values()))["validation"]) + " |",
           "|---|" + "---|" * len(next(iter(result["runs"].values()))["validation"])]
    for name, v in result["runs"].items():
        md.append(f"| {name} | " + " | ".join(
            f"{x['success']:.2f} / {x['median_peak_lin']:.2f} / {x['return']:.0f}"
            for x in v["validation"].values()) + " |")
    vb = result["baselines"]
    md.append("\nBaselines on validation: " + "; ".join(
        f"{b} {s['tune']['success']:.2f} / {s['tune']['median_peak_lin']:.2f} / "
        f"{s['tune']['return']:.0f}" for b, s in vb.items()))
    write_result(args.name, result, md, out=args.out)


if __name__ == "__main__":
    main()
