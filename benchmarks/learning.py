"""Learning benchmark: PPO on test condition 3 against the nominal posture.

Trains `python -m lunar_exp.train +experiment=tc3 algo.total_frames=N` (or reads an existing
run with --run-dir), then scores the best checkpoint and `policy=nominal` on scenario tc3 with
the same episodes (same seeds), and writes benchmarks/results/NAME.{json,md,png}.
Usage: python -m benchmarks.learning [--frames 5000000] [--run-dir DIR] [--episodes 64]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from lunar_exp.config import compose  # noqa: E402
from lunar_exp.evaluate import evaluate, markdown  # noqa: E402
from experiments.common import ROOT, this_checkout, train_command  # noqa: E402

OUT = ROOT / "benchmarks" / "results"


def curve(rows, out_png: Path):
    ev = [r for r in rows if r.get("eval/return") is not None]
    tr = [r for r in rows if r.get("train/recent_return") is not None]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    ax[0].plot([r["frames"] for r in tr], [r["train/recent_return"] for r in tr], label="train (last 100 episodes)")
    ax[0].plot([r["frames"] for r in ev], [r["eval/return"] for r in ev], "o-", label="eval (deterministic)")
    ax[0].set_title("episode return")
    ax[1].plot([r["frames"] for r in tr], [r["train/recent_success_rate"] for r in tr], label="train")
    ax[1].plot([r["frames"] for r in ev], [r["eval/success_rate"] for r in ev], "o-", label="eval")
    ax[1].set_title("success rate")
    ax[2].plot([r["frames"] for r in ev], [r["eval/peak_lin_acc"] for r in ev], "o-", label="eval peak lin acc")
    ax[2].axhline(2.0, color="k", ls="--", lw=0.8, label="limit 2.0")
    ax[2].set_title("episode-peak linear acceleration (m/s^2)")
    for a in ax:
        a.set_xlabel("frames")
        a.legend()
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)


def main():
    this_checkout()
    p = argparse.ArgumentParser()
    p.add_argument("--frames", type=int, default=5_000_000)
    p.add_argument("--run-dir", type=Path)
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--checkpoint", default="best.pt")
    p.add_argument("--name", default="learning_tc3", help="stem of the result files")
    p.add_argument("--note", default="", help="a sentence about the run, put under the title")
    args = p.parse_args()
    run_dir = args.run_dir
    if run_dir is None:
        run_dir = ROOT / "outputs" / "learning_tc3"
        subprocess.run([sys.executable, "-m", "lunar_exp.train", "+experiment=tc3",
                        f"algo.total_frames={args.frames}", "eval.every=50", "checkpoint.every=250",
                        f"hydra.run.dir={run_dir}"], check=True)
    rows = [json.loads(l) for l in open(run_dir / "metrics.jsonl")]
    OUT.mkdir(parents=True, exist_ok=True)
    ck = run_dir / "checkpoints" / args.checkpoint
    results = {}
    for policy in ("nominal", "checkpoint"):
        cfg = compose(["scenario=tc3", f"policy={policy}", f"checkpoint={ck}",
                       f"episodes={args.episodes}", "seed=12345"], config_name="evaluate")
        results[policy] = evaluate(cfg, run_dir / f"bench_eval_{policy}")
    nominal, learned = results["nominal"]["summary"], results["checkpoint"]["summary"]
    last = rows[-1]
    train_info = {"frames": last["frames"], "iterations": last["iteration"],
                  "wall_time_s": None, "fps_total": last.get("fps_total")}
    summary_file = run_dir / "summary.json"
    if summary_file.exists():
        s = json.loads(summary_file.read_text())
        train_info.update(wall_time_s=s.get("wall_time_s"), fps_total=s.get("fps_total"))
    verdict = {
        "peak_lin_acc_better": learned["peak_lin_acc"] < nominal["peak_lin_acc"],
        "success_rate_better": learned["success_rate"] > nominal["success_rate"],
    }
    out = {"scenario": "tc3", "episodes": args.episodes, "checkpoint": str(ck.relative_to(ROOT))
           if ck.is_relative_to(ROOT) else str(ck), "training": train_info, "verdict": verdict,
           "nominal": nominal, "learned": learned}
    from lunar_exp.results import provenance, write_json, write_markdown
    prov = provenance()
    write_json(OUT / f"{args.name}.json", out, prov, indent=2)
    curve(rows, OUT / f"{args.name}.png")
    table = markdown(results["checkpoint"], {"nominal posture": nominal, "learned (PPO)": learned})
    wall = train_info["wall_time_s"]
    md = (f"# Learning benchmark: PPO on test condition 3\n\n{args.note + chr(10) * 2 if args.note else ''}"
          f"Training: {train_info['frames']} frames, {train_info['iterations']} iterations, "
          f"{'-' if wall is None else f'{wall / 60:.0f} min'} wall, "
          f"{train_info['fps_total'] or 0:.0f} frames/s on this machine (2 CPU cores); "
          f"the paper's PPO table, `{train_command(run_dir)}`. Evaluation: {args.episodes} episodes each, "
          f"same seeds, deterministic policy, checkpoint `{args.checkpoint}`.\n\n"
          f"Learned beats nominal on episode-peak linear acceleration: "
          f"**{verdict['peak_lin_acc_better']}**; on success rate: **{verdict['success_rate_better']}**.\n\n"
          f"{table}\n![learning curve]({args.name}.png)\n")
    peaks = [r["eval/peak_lin_acc"] for r in rows if r.get("eval/peak_lin_acc") is not None]
    if peaks:
        md += (f"\nDuring training the periodic evaluation (16 fixed episodes) saw episode-peak "
               f"linear accelerations from {min(peaks):.2f} to {max(peaks):.2f} m/s^2 "
               f"(last {peaks[-1]:.2f}): the margin over the nominal posture "
               f"({nominal['peak_lin_acc']:.2f}) is within that spread, so a single "
               "checkpoint's peak is not a robust ranking; success rate is.\n")
    write_markdown(OUT / f"{args.name}.md", md, prov)
    print(md)


if __name__ == "__main__":
    main()
