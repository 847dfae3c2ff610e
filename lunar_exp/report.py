"""python -m lunar_exp.report RUN_DIR_OR_SWEEP_DIR... [--out DIR] [--include FILE.md ...]

Reads local run dirs (no wandb server needed): each run's run_info.json (Hydra choices, seed),
metrics.jsonl and summary.json. Writes report.md with the comparison table of the reward
variants (mean +- std over seeds of the last evaluation) and learning curves (PNG), followed by
any included Markdown (test-condition tables, phase analysis)."""
from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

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


def load_run(d: Path) -> dict:
    info = json.loads((d / "run_info.json").read_text()) if (d / "run_info.json").exists() else {}
    rows = [json.loads(l) for l in open(d / "metrics.jsonl") if l.strip()]
    variant = info.get("choices", {}).get("reward", "unknown")
    return {"dir": d, "variant": variant, "seed": info.get("seed"), "rows": rows,
            "last_eval": next((r for r in reversed(rows) if r.get("eval/return") is not None), {})}


def comparison(runs) -> tuple[str, dict]:
    by = defaultdict(list)
    for r in runs:
        by[r["variant"]].append(r)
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
        table.append(f"| {variant} | {seeds} | {frames} | " + " | ".join(cells) + " |")
        data[variant] = d
    return "\n".join(table) + "\n", data


def curves(runs, png: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = defaultdict(list)
    for r in runs:
        by[r["variant"]].append(r)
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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("paths", nargs="+", help="run dirs or sweep dirs (searched recursively)")
    p.add_argument("--out", default="report", help="output directory")
    p.add_argument("--title", default="Reward ablation")
    p.add_argument("--include", nargs="*", default=[], help="Markdown files appended to the report")
    args = p.parse_args(argv)
    runs = [load_run(d) for d in find_runs(args.paths)]
    if not runs:
        raise SystemExit(f"report: no run dirs (with metrics.jsonl) under {args.paths}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table, data = comparison(runs)
    curves(runs, out / "learning_curves.png")
    md = [f"# {args.title}\n", f"{len(runs)} runs from {', '.join(map(str, args.paths))}; "
          "each cell is the mean +- std over seeds of the run's last evaluation.\n", table,
          "![learning curves](learning_curves.png)\n"]
    for inc in args.include:
        md.append(Path(inc).read_text())
    (out / "report.md").write_text("\n".join(md))
    (out / "report.json").write_text(json.dumps(data, indent=2))
    print("\n".join(md[:3]))
    return out


if __name__ == "__main__":
    main()
