"""python -m lunar_exp.report RUN_DIR_OR_SWEEP_DIR... [--out DIR] [--include FILE.md ...]
                            [--baselines nominal,impedance]

Reads local run dirs (no wandb server needed): each run's run_info.json (overrides, seed),
metrics.jsonl and, for a run without recorded overrides, config.yaml; a file it cannot read
is refused in one line naming it (exit 2). Writes report.md with the comparison table of the
reward variants (mean +- std over seeds of the last evaluation), learning curves (PNG) and
links to each run's evaluation videos (videos/), followed by any included Markdown
(test-condition tables, phase analysis). With --baselines, the nominal posture and the classical controller
are scored on the runs' own periodic-evaluation episodes and shown as rows beside them."""
from __future__ import annotations

import argparse
import json
import os
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from lunar_exp import jsonio
from lunar_exp.rundir import WriteError, atomic_write
from lunar_exp.rl.logger import condition
from lunar_exp.task.metrics import METRICS as EPISODE_METRICS

# The report's columns: the last evaluation's episode metrics (lunar_exp.task.metrics), then
# the training return.
_SHOWN = ("return", "success_rate", "peak_lin_acc", "peak_ang_acc", "compression", "max_abs_pitch")
METRICS = [(f"eval/{k}", label, fmt) for k, label, fmt in EPISODE_METRICS if k in _SHOWN] + \
    [("train/recent_return", "train return", "{:.1f}")]


class ReportInputError(ValueError):
    """A run dir's file the report cannot read; str(): one line naming the file (and line)."""


def find_runs(paths) -> list[Path]:
    runs = []
    for p in map(Path, paths):
        runs += sorted({m.parent for m in p.rglob("metrics.jsonl")})
    return runs


# The keys of a metrics row the report reads, each a number or null (others, such as a video's
# path, are not read).
_NUMBERS = ("iteration", *(k for k, _, _ in METRICS), "eval/return", "eval/success_rate",
            "eval/peak_lin_acc")


def _kind(v) -> str:
    """A parsed JSON value's kind, in JSON's words."""
    return {list: "array", type(None): "null", str: "string", bool: "true/false"}.get(
        type(v), "number")


def _number(v) -> bool:
    return v is None or isinstance(v, (int, float)) and not isinstance(v, bool)


def read_rows(path: Path) -> list[dict]:
    """The rows of a metrics.jsonl. A last line without its newline that does not parse is a
    write the run was killed in: the run is read up to it, with one warning naming the file and
    the line. Any other line that is not a row (not UTF-8, not JSON, not an object, no
    integer `frames`, a read metric that is not a number) is a ReportInputError naming the
    file and the line."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ReportInputError(f"{path}: unreadable ({e.strerror})") from None
    lines = data.split(b"\n")
    rows = []
    for n, raw in enumerate(lines, 1):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            if n == len(lines):             # no newline after it: killed mid-write
                print(f"report: warning: {path}:{n}: unreadable line; the run is read up to "
                      f"line {n - 1}", file=sys.stderr)
                break
            why = "not UTF-8" if isinstance(e, UnicodeDecodeError) else "not JSON"
            raise ReportInputError(f"{path}:{n}: {why}; every line must be a JSON object") from None
        if not isinstance(row, dict):
            raise ReportInputError(f"{path}:{n}: a JSON {_kind(row)}, not an object (a "
                                   "metrics row)")
        frames = row.get("frames")
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 0:
            raise ReportInputError(f"{path}:{n}: 'frames' is {frames!r}; every row needs its "
                                   "frame count (an integer >= 0)")
        for k in _NUMBERS:
            if not _number(row.get(k)):
                raise ReportInputError(f"{path}:{n}: {k!r} is {row[k]!r}; must be a number or "
                                       "null")
        rows.append(row)
    return rows


# run_info.json: key -> the types the report reads it as (every key optional).
_INFO = {"seed": (int, type(None)), "overrides": list, "choices": dict,
         "total_frames": (int, type(None)), "group": (str, type(None))}


def read_info(d: Path) -> dict:
    path = d / "run_info.json"
    if not path.exists():
        return {}
    try:
        info = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as e:
        raise ReportInputError(f"{path}: unreadable ({e.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ReportInputError(f"{path}: not a JSON object (UTF-8)") from None
    if not isinstance(info, dict):
        raise ReportInputError(f"{path}: a JSON {_kind(info)}, not an object")
    for k, kinds in _INFO.items():
        if k in info and (isinstance(info[k], bool) or not isinstance(info[k], kinds)):
            raise ReportInputError(f"{path}: {k!r} is {info[k]!r}, not a "
                                   f"{getattr(kinds, '__name__', None) or kinds[0].__name__}")
    if not all(isinstance(o, str) for o in info.get("overrides", [])):
        raise ReportInputError(f"{path}: 'overrides' must be a list of strings")
    return info


def _recorded_config(d: Path) -> dict:
    """The run's resolved config.yaml as flat {dotted key: value}, without the keys that do not
    make a condition (rl/logger.NOT_A_CONDITION) and the frame budget (the report's own split);
    {} without one."""
    from omegaconf import OmegaConf

    path = d / "config.yaml"
    if not path.is_file():
        return {}
    try:
        tree = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    except Exception as e:  # noqa: BLE001 - YAML or interpolation errors: the file is damaged
        raise ReportInputError(f"{path}: unreadable ({str(e).splitlines()[0][:120]})") from None
    if not isinstance(tree, dict):
        raise ReportInputError(f"{path}: not a mapping")
    flat = {}

    def walk(node, prefix):
        for k, v in node.items():
            if isinstance(v, dict) and v:
                walk(v, f"{prefix}{k}.")
            else:
                flat[f"{prefix}{k}"] = v
    walk(tree, "")
    return {k: v for k, v in flat.items()
            if k != "algo.total_frames" and condition([f"{k}=x"]) != "default"}


def load_run(d: Path) -> dict | None:
    info = read_info(d)
    rows = read_rows(d / "metrics.jsonl")
    if not rows:
        print(f"report: warning: {d / 'metrics.jsonl'}: no rows; run skipped", file=sys.stderr)
        return None
    # A condition is its overrides and its frame budget: unlike budgets never average.
    budget = info.get("total_frames", rows[-1].get("frames"))
    # A run without recorded overrides (train.run() from Python) is told apart by its config.
    label = condition(info["overrides"]) if "overrides" in info else \
        info.get("choices", {}).get("reward", "unknown")
    return {"dir": d, "variant": label, "budget": budget, "seed": info.get("seed"),
            "config": None if "overrides" in info else _recorded_config(d), "rows": rows,
            "last_eval": next((r for r in reversed(rows) if r.get("eval/return") is not None), {})}


def _split_unrecorded(runs) -> None:
    """Runs without recorded overrides that share a label but not their config get the keys
    their configs differ in added to it: `unknown (env.slope=0)`, `unknown (env.slope=8)`, never
    one average of both."""
    by = defaultdict(list)
    for r in runs:
        if r["config"] is not None:
            by[r["variant"]].append(r)
    for label, rs in by.items():
        keys = sorted({k for r in rs for k in r["config"]}
                      - {k for k in rs[0]["config"]
                         if all(r["config"].get(k, object()) == rs[0]["config"][k] for r in rs)})
        if keys:
            for r in rs:
                r["variant"] = f"{label} (" + " ".join(
                    f"{k}={r['config'].get(k)}" for k in keys) + ")"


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


def _cannot_write(e: WriteError):
    print(f"report: cannot write {e}", file=sys.stderr)
    sys.exit(3)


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
    included = []
    for inc in args.include:
        if not Path(inc).is_file():
            _refuse(f"--include {inc}: no such file")
        try:
            included.append(Path(inc).read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError) as e:
            _refuse(f"--include {inc}: unreadable ({getattr(e, 'strerror', None) or 'not UTF-8'})")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        _refuse(f"--out {out}: a file, not a directory")
    above = next((p for p in out.parents if p.exists()), None)
    if above is not None and not above.is_dir():
        _refuse(f"--out {out}: under {above}, a file")
    if (out / "report.md").exists():
        _refuse(f"--out {out}: already holds a report; choose another directory")
    try:
        runs = [r for r in map(load_run, find_runs(args.paths)) if r is not None]
    except ReportInputError as e:
        _refuse(str(e))
    if not runs:
        _refuse(f"no run dirs (with metrics.jsonl) under {', '.join(args.paths)}")
    _split_unrecorded(runs)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        _refuse(f"--out {out}: cannot make it ({e.strerror})")
    table, data = comparison(runs)
    if baselines:
        rows, base = baseline_rows(runs, baselines)
        table += "\n".join(rows) + "\n"
        data.update(base)
    try:
        curves(runs, out / "learning_curves.png")
    except OSError as e:
        _cannot_write(WriteError(out / "learning_curves.png", e))
    # The inputs as seen from the report's dir: no absolute path of this machine in report.md.
    sources = ", ".join(os.path.relpath(Path(p).resolve(), out.resolve()) for p in args.paths)
    md = [f"# {args.title}\n", f"{len(runs)} runs from {sources}; "
          "each cell is the mean +- std over seeds of the run's last evaluation.\n", table,
          "![learning curves](learning_curves.png)\n"]
    md.append(video_links(runs, out))
    md += included
    try:
        atomic_write(out / "report.md", "\n".join(md))
        atomic_write(out / "report.json", jsonio.dumps(data, indent=2))
    except WriteError as e:
        _cannot_write(e)
    print("\n".join(md[:3]))
    return out


def console() -> None:
    """The lunar-report entry point: exit 0 once the report is written (main returns its dir,
    which a console script would take for an exit status)."""
    main()


if __name__ == "__main__":
    console()
