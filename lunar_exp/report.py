"""python -m lunar_exp.report RUN_DIR_OR_SWEEP_DIR... [--out DIR] [--include FILE.md ...]
                            [--baselines nominal,impedance]

Reads local run dirs (no wandb server needed): each run's run_info.json (Hydra choices, seed),
metrics.jsonl and summary.json. Writes report.md with the comparison table of the reward
variants (mean +- std over seeds of the last evaluation), learning curves (PNG) and links to
each run's evaluation videos (videos/), followed by any included Markdown (test-condition
tables, phase analysis). With --baselines, the nominal posture and the classical controller
are scored on the runs' own periodic-evaluation episodes and shown as rows beside them."""
from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from lunar_exp import jsonio
from lunar_exp.rl.logger import condition
from lunar_exp.task.metrics import METRICS as EPISODE_METRICS

# The report's columns: the last evaluation's episode metrics (lunar_exp.task.metrics), then
# the training return.
_SHOWN = ("return", "success_rate", "peak_lin_acc", "peak_ang_acc", "compression", "max_abs_pitch")
METRICS = [(f"eval/{k}", label, fmt) for k, label, fmt in EPISODE_METRICS if k in _SHOWN] + \
    [("train/recent_return", "train return", "{:.1f}")]


def find_runs(paths) -> list[Path]:
    runs = []
    for p in map(Path, paths):
        runs += sorted({m.parent for m in p.rglob("metrics.jsonl")})
    return runs


def _label(info: dict) -> str:
    """What a run is a run of (rl/logger.condition), or for runs without recorded overrides
    the reward choice."""
    if "overrides" in info:
        return condition(info["overrides"])
    return info.get("choices", {}).get("reward", "unknown")


def read_rows(path: Path) -> list[dict]:
    """The rows of a metrics.jsonl up to its last whole line; a corrupt or truncated line ends
    the read with one warning naming the file and the line."""
    rows = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                print(f"report: warning: {path}:{n}: unreadable line; the run is read up to "
                      f"line {n - 1}", file=sys.stderr)
                break
    return rows


def load_run(d: Path) -> dict | None:
    try:
        info = json.loads((d / "run_info.json").read_text()) if (d / "run_info.json").exists() else {}
    except json.JSONDecodeError:
        print(f"report: warning: {d / 'run_info.json'}: unreadable; run skipped", file=sys.stderr)
        return None
    rows = read_rows(d / "metrics.jsonl")
    if not rows:
        print(f"report: warning: {d / 'metrics.jsonl'}: no rows; run skipped", file=sys.stderr)
        return None
    # A condition is its overrides and its frame budget: unlike budgets never average.
    budget = info.get("total_frames", rows[-1].get("frames"))
    return {"dir": d, "variant": _label(info), "budget": budget, "seed": info.get("seed"),
            "rows": rows,
            "last_eval": next((r for r in reversed(rows) if r.get("eval/return") is not None), {})}


def _by_condition(runs) -> dict:
    by = defaultdict(list)
    for r in runs:
        by[r["variant"]].append(r)
    # The same overrides at two frame budgets are two conditions: the budget joins the name.
    split = {v for v, rs in by.items() if len({r["budget"] for r in rs}) > 1}
    out = defaultdict(list)
    for r in runs:
        out[f"{r['variant']} @ {r['budget']} frames" if r["variant"] in split else r["variant"]].append(r)
    return out


def comparison(runs) -> tuple[str, dict]:
    by = _by_condition(runs)
    table = ["| variant | seeds | frames | " + " | ".join(m[1] for m in METRICS) + " |",
             "|---|---|---|" + "---|" * len(METRICS)]
    data = {}
    for variant, rs in sorted(by.items()):
        cells, d = [], {}
        for key, _, fmt in METRICS:
            vals = np.array([r["last_eval"].get(key, r["rows"][-1].get(key)) for r in rs], float)
            vals = vals[np.isfinite(vals)]
            if len(vals):
                d[key] = {"mean": float(vals.mean()), "std": float(vals.std()), "n": int(len(vals))}
                cells.append(f"{fmt.format(vals.mean())} +- {fmt.format(vals.std())}")
            else:
                cells.append("-")
        frames = int(np.mean([r["rows"][-1]["frames"] for r in rs]))
        seeds = ",".join(str(r["seed"]) for r in rs)
        if len({r["seed"] for r in rs}) < len(rs):
            # The same seed twice is a repeat (or a resumed run), not an independent sample.
            print(f"report: warning: {variant}: runs share a seed ({seeds}); the +- is not a "
                  "spread over independent seeds", file=sys.stderr)
            seeds += " (repeated)"
        table.append(f"| {variant} | {seeds} | {frames} | " + " | ".join(cells) + " |")
        data[variant] = d
    return "\n".join(table) + "\n", data


def baseline_rows(runs, names) -> tuple[list[str], dict]:
    """Table rows of baseline policies on the periodic evaluation's episodes of the first run
    (its scenario, eval.seed, eval.episodes and eval.stream, with its task and reward): the
    lines the learned variants are read against."""
    from omegaconf import OmegaConf

    from lunar_exp.config import compose
    from lunar_exp.envs.factory import make_env, periodic_stream, scenario_randomization
    from lunar_exp.evaluate import load_policy, policy_config
    from lunar_exp.rl.policies import evaluate_policy
    from lunar_exp.task.metrics import summarize

    run_cfg = OmegaConf.load(runs[0]["dir"] / "config.yaml")
    # a run from before a config group existed takes today's default for it
    base = compose([], config_name="evaluate")
    OmegaConf.set_struct(base, False)      # the run may carry keys the defaults lack (params)
    cfg = OmegaConf.merge(base, run_cfg)
    rand = scenario_randomization(cfg)
    rows, data = [], {}
    for name in names:
        cfg.policy = name
        on_base = policy_config(cfg)
        env = make_env(on_base, int(cfg.eval.episodes), seed=int(cfg.eval.seed),
                       randomization=rand, purpose=periodic_stream(cfg))
        summary = summarize(evaluate_policy(env, load_policy(on_base)[0], int(cfg.eval.episodes),
                                            int(cfg.env.episode_steps)))
        env.close()
        d = {f"eval/{k}": v for k, v in summary.items()}
        cells = [fmt.format(d[key]) if d.get(key) is not None else "-" for key, _, fmt in METRICS]
        rows.append(f"| baseline: {name} | - | - | " + " | ".join(cells) + " |")
        data[f"baseline: {name}"] = {key: {"mean": d[key], "std": 0.0, "n": 1}
                                     for key, _, _ in METRICS if d.get(key) is not None}
    return rows, data


def curves(runs, png: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = _by_condition(runs)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, (key, label) in zip(axes, [("eval/return", "eval return"),
                                       ("eval/success_rate", "eval success rate"),
                                       ("eval/peak_lin_acc", "eval peak lin acc (m/s^2)")]):
        for variant, rs in sorted(by.items()):
            series = [[(row["frames"], row[key]) for row in r["rows"] if row.get(key) is not None]
                      for r in rs]
            n = min(len(s) for s in series)
            if n == 0:
                continue
            x = np.array([p[0] for p in series[0][:n]])
            y = np.array([[p[1] for p in s[:n]] for s in series])
            ax.plot(x, y.mean(0), label=f"{variant} (n={len(rs)})")
            ax.fill_between(x, y.mean(0) - y.std(0), y.mean(0) + y.std(0), alpha=0.2)
        ax.set_title(label)
        ax.set_xlabel("frames")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def video_links(runs, out: Path) -> str:
    """Links (relative to the report) to each run's evaluation videos (run_dir/videos/, written
    every eval.video_every evaluations), newest last; empty when no run has any."""
    import os

    lines = []
    for r in runs:
        videos = sorted((r["dir"] / "videos").glob("*.mp4"))
        if videos:
            links = ", ".join(f"[{v.stem.removeprefix('eval_')}]({os.path.relpath(v, out)})"
                              for v in videos)
            lines.append(f"* {r['variant']} (seed {r['seed']}, {r['dir'].name}): {links}")
    return "## Evaluation videos\n\n" + "\n".join(lines) + "\n" if lines else ""


def _refuse(msg: str):
    print(f"report: {msg}", file=sys.stderr)
    sys.exit(2)


class _Parser(argparse.ArgumentParser):
    def error(self, message):          # one line, exit 2, like every other refusal
        _refuse(message)


def main(argv=None):
    p = _Parser(description=__doc__.splitlines()[0])
    p.add_argument("paths", nargs="+", help="run dirs or sweep dirs (searched recursively)")
    p.add_argument("--out", default="report", help="output directory")
    p.add_argument("--title", default="Reward ablation")
    p.add_argument("--include", nargs="*", default=[], help="Markdown files appended to the report")
    p.add_argument("--baselines", default="", help="comma-separated: nominal, impedance")
    args = p.parse_args(argv)
    baselines = [b for b in args.baselines.split(",") if b]
    for b in baselines:
        if b not in ("nominal", "impedance"):
            _refuse(f"--baselines {b}: allowed nominal, impedance")
    for path in args.paths:
        if not Path(path).is_dir():
            _refuse(f"{path}: no such directory")
    runs = [r for r in map(load_run, find_runs(args.paths)) if r is not None]
    if not runs:
        _refuse(f"no run dirs (with metrics.jsonl) under {', '.join(args.paths)}")
    for inc in args.include:
        if not Path(inc).is_file():
            _refuse(f"--include {inc}: no such file")
    out = Path(args.out)
    if (out / "report.md").exists():
        _refuse(f"--out {out}: already holds a report; choose another directory")
    out.mkdir(parents=True, exist_ok=True)
    table, data = comparison(runs)
    if baselines:
        rows, base = baseline_rows(runs, baselines)
        table += "\n".join(rows) + "\n"
        data.update(base)
    curves(runs, out / "learning_curves.png")
    md = [f"# {args.title}\n", f"{len(runs)} runs from {', '.join(map(str, args.paths))}; "
          "each cell is the mean +- std over seeds of the run's last evaluation.\n", table,
          "![learning curves](learning_curves.png)\n"]
    md.append(video_links(runs, out))
    for inc in args.include:
        md.append(Path(inc).read_text())
    (out / "report.md").write_text("\n".join(md))
    (out / "report.json").write_text(jsonio.dumps(data, indent=2))
    print("\n".join(md[:3]))
    return out


def console() -> None:
    """The lunar-report entry point: exit 0 once the report is written (main returns its dir,
    which a console script would take for an exit status)."""
    main()


if __name__ == "__main__":
    console()
