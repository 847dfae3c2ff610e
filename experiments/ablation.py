"""The paper's ablation study: every arm of conf/ablation/ over seeds at the default budget,
scored like with like, in one report and one wandb group (method: docs/ablation.md).

1. Trains the study as one Hydra multirun of `python -m lunar_exp.train -m +ablation=ARMS
   seed=SEEDS` (--launcher joblib: --jobs at a time here; submitit_slurm or lunar_slurm on a
   cluster) into RUNS/<arm>-s<seed>/<attempt> with study.resume=true: run again, a killed
   study continues (finished runs train nothing, killed ones resume from their newest
   checkpoint, diverged ones are reported and not retried; lunar_exp/study.py). While it
   trains, OUT/state.json says where every run is. A run that has ended and been scored is
   recorded in OUT/runs/<run>.json (committed: a checkout without its run dir trains and
   scores nothing recorded; docs/ablation.md "Records"), and the report is computed from the
   records.
2. Scores every finished run's best.pt (chosen on its validation episodes) and both baselines
   (the nominal posture, the classical controller) on the same test episodes of the test
   stream (evaluation seed 0): --episodes, by default 256 of the envelope and 64 of each of
   tc1-tc3, under the default reward and task; each evaluation is kept in RUNS/evals/ and
   records a hash of its drawn episodes, and the report refuses to compare unequal ones.
3. Writes OUT/report.{json,md} (with provenance), learning_curves.png, phases.png: per arm
   success, median and 95th-percentile episode peaks, the shares under the limits and the
   return (mean +- std over seeds), each arm's paired difference to `full` per metric with a
   bootstrap interval and a verdict, and the phase analysis; then logs its tables and figures
   to one summary run in the study's wandb group.

Run: python -m experiments.ablation [--arms A,B,...] [--seeds 0,1,2] [--launcher joblib]
     [--jobs 2] [--episodes random=256,tc1=64,tc2=64,tc3=64] [--name ablation] [--runs DIR]
     [--out DIR] [--bootstrap 2000] [--no-train] [--ship NAME] [train overrides ...]
Run again on a finished study it trains nothing and rewrites the same report. The README's
table comes from OUT/report.json: python -m lunar_exp.results --readme.
"""
from __future__ import annotations

import argparse
import functools
import hashlib
import json
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from experiments.common import RESULTS, ROOT, executor, this_checkout

ARMS_DIR = ROOT / "conf" / "ablation"
REFERENCE = "full"
BASELINES = ("nominal", "impedance")
SCENARIOS = {"random": 256, "tc1": 64, "tc2": 64, "tc3": 64}
LAUNCHERS = ("joblib", "basic", "submitit_local", "submitit_slurm")   # and conf/hydra/launcher/
EVAL_SEED = 0
# Keys the study sets itself: a run's arm, seed, resume point and place.
OWNED = ("seed", "study.", "resume", "ablation", "hydra.sweep.", "hydra/launcher",
         "hydra.launcher.n_jobs")
POLL_S = 10.0
CONTROLLER = "impedance"            # the classical baseline the default run must beat
MIN_SUCCESS = 0.95
POLICIES = ROOT / "policies"
# (key, label, per-episode value, statistic, higher is better, format); the limits: conf/task.
METRICS = (
    ("success", "success", "success", "mean", True, "{:.2f}"),
    ("median_peak_lin", "median peak lin (m/s^2)", "peak_lin_acc", "median", False, "{:.2f}"),
    ("p95_peak_lin", "p95 peak lin (m/s^2)", "peak_lin_acc", "p95", False, "{:.2f}"),
    ("median_peak_ang", "median peak ang (rad/s^2)", "peak_ang_acc", "median", False, "{:.2f}"),
    ("p95_peak_ang", "p95 peak ang (rad/s^2)", "peak_ang_acc", "p95", False, "{:.2f}"),
    ("lin_within", "peak lin <= {lin}", "lin_within", "mean", True, "{:.2f}"),
    ("ang_within", "peak ang <= {ang}", "ang_within", "mean", True, "{:.2f}"),
    ("return", "return", "return", "mean", True, "{:.1f}"),
)
PHASE_COLUMNS = (("duration_s", "duration (s)", "{:.3f}"),
                 ("peak_lin_acc", "peak lin (m/s^2)", "{:.2f}"),
                 ("peak_ang_acc", "peak ang (rad/s^2)", "{:.2f}"),
                 ("compression", "compression (m)", "{:.3f}"),
                 ("max_attitude", "max roll or pitch (deg)", "{:.2f}"))


def refuse(message: str):
    print(f"ablation: {message}", file=sys.stderr)
    sys.exit(2)


class _Parser(argparse.ArgumentParser):
    def error(self, message):              # one line, exit 2, as every refusal
        refuse(message)


def all_arms() -> list[str]:
    """Every arm of conf/ablation/, the reference first: its runs train first, so that every
    arm finished after it can be compared as the study goes."""
    rest = sorted(p.stem for p in ARMS_DIR.glob("*.yaml") if p.stem != REFERENCE)
    return [REFERENCE, *rest]


def _ints(text: str, what: str) -> list[int]:
    try:
        out = [int(s) for s in text.split(",")]
    except ValueError:
        refuse(f"{what} {text}: comma-separated integers")
    if len(set(out)) != len(out):
        refuse(f"{what} {text}: a value twice")
    return out


def _episodes(text: str) -> dict:
    out = {}
    for part in text.split(","):
        name, _, n = part.partition("=")
        if name not in SCENARIOS or not n.isdigit() or not 1 <= int(n) <= 4096:
            refuse(f"--episodes {part}: SCENARIO=N with SCENARIO one of {list(SCENARIOS)} "
                   "and N in [1, 4096]")
        out[name] = int(n)
    return out


def parse(argv):
    p = _Parser(prog="python -m experiments.ablation", description=__doc__.splitlines()[0])
    p.add_argument("--arms", default="all", help="comma-separated arms of conf/ablation/ "
                   "(full among them) or all (default)")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--launcher", default="joblib",
                   help="hydra/launcher: joblib (here), submitit_slurm or lunar_slurm (a cluster)")
    p.add_argument("--jobs", type=int, default=2, help="joblib: runs at a time (one thread each)")
    p.add_argument("--episodes", default=",".join(f"{k}={v}" for k, v in SCENARIOS.items()),
                   help="test episodes per scenario, the first of the test stream; a "
                        "scenario left out keeps its default (%(default)s)")
    p.add_argument("--name", default="ablation", help="the study: its wandb group, RUNS, OUT")
    p.add_argument("--runs", type=Path, help="the study's run dirs (default: runs/NAME)")
    p.add_argument("--out", type=Path, help="its results (default: experiments/results/NAME)")
    p.add_argument("--bootstrap", type=int, default=2000, help="bootstrap replicates")
    p.add_argument("--no-train", action="store_true", help="score and report the finished runs")
    p.add_argument("--ship", metavar="NAME", help=f"after the report: {REFERENCE}'s seed landing "
                   f">= {MIN_SUCCESS} of the first scenario's test episodes, softer than the "
                   "controller everywhere if any is, with the lowest median peak there; its "
                   "best.pt as policies/NAME.pt, named in policies/README.md (refused if "
                   "policies/NAME.pt exists)")
    p.add_argument("overrides", nargs="*", help="train overrides for every run (e.g. "
                   "+experiment=smoke); keys the study sets itself are refused")
    args = p.parse_args(argv)
    from lunar_exp.study import NAME

    if not NAME.match(args.name):
        refuse(f"--name {args.name}: letters, digits, '_', '.' or '-'")
    known = all_arms()
    args.arms = known if args.arms == "all" else args.arms.split(",")
    for a in args.arms:
        if a not in known:
            refuse(f"--arms {a}: no conf/ablation/{a}.yaml; known: {known}")
    if len(set(args.arms)) != len(args.arms):
        refuse(f"--arms {','.join(args.arms)}: an arm twice")
    if REFERENCE not in args.arms:
        refuse(f"--arms {','.join(args.arms)}: needs {REFERENCE}, the arm every other is "
               "compared with")
    args.seeds = _ints(args.seeds, "--seeds")
    from lunar_exp.seeding import MAX_SEED

    for s in args.seeds:
        if not 0 <= s <= MAX_SEED:
            refuse(f"--seeds {s}: seeds are integers in [0, 2**32)")
    args.episodes = {**SCENARIOS, **_episodes(args.episodes)}
    if args.jobs < 1:
        refuse(f"--jobs {args.jobs}: at least 1")
    if args.bootstrap < 100:
        refuse(f"--bootstrap {args.bootstrap}: at least 100")
    if args.launcher not in LAUNCHERS and not (ROOT / "conf" / "hydra" / "launcher" /
                                               f"{args.launcher}.yaml").is_file():
        refuse(f"--launcher {args.launcher}: one of {list(LAUNCHERS)} or conf/hydra/launcher/")
    for o in args.overrides:
        key = o.split("=")[0].lstrip("+~")
        if key.startswith(OWNED) or key in ("-m", "--multirun"):
            refuse(f"{o}: the study sets {key} itself (--seeds, --arms, --launcher, --jobs, "
                   "--runs)")
    if args.ship is not None:
        if not NAME.match(args.ship):
            refuse(f"--ship {args.ship}: letters, digits, '_', '.' or '-'")
        if (POLICIES / f"{args.ship}.pt").exists():
            refuse(f"--ship {args.ship}: policies/{args.ship}.pt exists; move it away (it is in "
                   "git) or ship under another name")
    args.runs = (args.runs or ROOT / "runs" / args.name).resolve()
    args.out = args.out or RESULTS / args.name
    return args


# ------------------------------------------------------------------ what the study is

def identity(args) -> dict:
    """What makes two invocations the same study (a study's results are never mixed with
    another's)."""
    return {"name": args.name, "arms": list(args.arms), "seeds": list(args.seeds),
            "episodes": dict(args.episodes), "overrides": list(args.overrides),
            "runs": _shown(args.runs)}


def _shown(p: Path) -> str:
    p = Path(p).resolve()
    try:
        return p.relative_to(ROOT).as_posix()
    except ValueError:
        return str(p)


def check_out(args) -> None:
    """--out holds this study's results or none: never another's. The same study with more
    arms or seeds is the same study grown (its records are per run)."""
    out = Path(args.out)
    state = out / "state.json"
    if state.is_file():
        try:
            mine = json.loads(state.read_text()).get("study")
        except ValueError:
            refuse(f"--out {out}: {state} is unreadable; move it away")
        now = identity(args)
        diff = sorted(k for k in now if (mine or {}).get(k) != now[k])
        grown = [k for k in ("arms", "seeds") if k in diff
                 and isinstance((mine or {}).get(k), list) and set(mine[k]) <= set(now[k])]
        if set(diff) - set(grown):
            refuse(f"--out {out}: holds another study's results ({', '.join(diff)} differ); "
                   "choose another --out or --name")
        for k in grown:      # more arms or seeds: every recorded run stays what it was
            print(f"ablation: the study {args.name} grows by {k} "
                  f"{', '.join(str(x) for x in now[k] if x not in mine[k])}", file=sys.stderr)
    elif any((out / f).exists() for f in ("report.json", "report.md")):
        refuse(f"--out {out}: holds a report that is not this study's; choose another --out")


def train_config(args, arm: str, seed: int):
    from lunar_exp.config import compose

    return compose([f"+ablation={arm}", f"seed={seed}", f"study.name={args.name}",
                    f"hydra/launcher={args.launcher}", *args.overrides])


def check_configs(args) -> None:
    """Every run's config and every evaluation's config compose and validate (one line, exit
    2), before anything trains; the arm names itself and the test episodes keep the robot."""
    from lunar_exp.rl.checkpoint import meaning_overrides, robot_signature
    from lunar_exp.validate import ConfigError, validate

    for arm in args.arms:
        try:
            cfg = train_config(args, arm, args.seeds[0])
            validate(cfg)
        except ConfigError as e:
            refuse(f"+ablation={arm}: {e}")
        except Exception as e:  # noqa: BLE001 - a composition error is the user's input
            refuse(f"+ablation={arm}: {str(e).strip().splitlines()[0]}")
        if cfg.study.arm != arm:
            refuse(f"conf/ablation/{arm}.yaml: sets study.arm={cfg.study.arm}; an arm names "
                   "itself")
        from omegaconf import OmegaConf

        meaning = meaning_overrides(OmegaConf.to_container(cfg, resolve=True))
        ev, _ = eval_config(meaning, "random", 1, checkpoint=None)
        if robot_signature(ev) != robot_signature(cfg):
            refuse(f"{' '.join(args.overrides)}: changes the robot; the test episodes are "
                   "scored on the default robot (conf/robot)")


# ------------------------------------------------------------------ training

def run_folder(args, arm: str, seed: int) -> Path:
    from lunar_exp.study import run_name

    return args.runs / run_name(arm, seed)


def runs_of(args) -> dict:
    """run name -> Recorded where the study has recorded the run, else lunar_exp.study.Run
    (its run folder as it is), in arm then seed order."""
    from lunar_exp.study import inspect

    out = {}
    for f in (run_folder(args, a, s) for a in args.arms for s in args.seeds):
        record = load_record(args, f.name)
        out[f.name] = inspect(f) if record is None else Recorded(record, inspect(f))
    return out


def train_command(args) -> list[str]:
    from lunar_exp.study import SUBDIR

    cmd = [sys.executable, "-m", "lunar_exp.train", "-m", f"+ablation={','.join(args.arms)}",
           f"seed={','.join(map(str, args.seeds))}", f"hydra/launcher={args.launcher}"]
    if args.launcher == "joblib":
        cmd += [f"hydra.launcher.n_jobs={args.jobs}"] + (["threads=1"] if args.jobs > 1 else [])
    return cmd + [f"study.name={args.name}", "study.resume=true",
                  f"study.records={_shown(records_dir(args))}",
                  f"hydra.sweep.dir={args.runs}", f"hydra.sweep.subdir='{SUBDIR}'",
                  *args.overrides]


def _settle(args, pgid: int, timeout: float = 300.0) -> None:
    """After the launcher has ended: until no run is held by a job (a stopped job writes
    last.pt, evaluates once and closes its logs first), then what is left of the group ends
    (a launcher ended by the stop leaves its pool's idle workers behind)."""
    import os

    deadline = time.time() + timeout
    while time.time() < deadline and any(r.state == "running" for r in runs_of(args).values()):
        time.sleep(0.5)
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def train(args, update) -> None:
    """The multirun, unless every run has finished; as runs change state, `update(True)`
    scores and records the ended ones and rewrites the state (a session that ends mid-study
    keeps every run recorded by then). A stop (Ctrl-C, SIGTERM) reaches every job, which
    checkpoints; `update(False)` then records where they stopped: the next call continues."""
    from lunar_exp.study import ENDED

    runs = runs_of(args)
    todo = [n for n, r in runs.items() if r.state not in ENDED]
    if not todo:
        ended = "finished" if all(r.state == "finished" for r in runs.values()) else \
            "finished or diverged"
        print(f"ablation: all {len(runs)} runs {ended}; nothing to train")
        return
    cmd = train_command(args)
    print(f"ablation: {len(todo)} of {len(runs)} runs to train or continue: "
          f"{' '.join(cmd[1:])}", flush=True)
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True)
    stopped = []

    def forward(signum, frame):               # the jobs run in their own session
        import os

        stopped.append(signum)
        try:
            os.killpg(proc.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    old = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        seen = None
        while proc.poll() is None:
            time.sleep(POLL_S)
            now = {n: r.state for n, r in runs_of(args).items()}
            if now != seen:
                try:
                    update(True)
                except Exception:               # a stop also ends the scoring's workers
                    if not stopped:
                        raise
                seen = now
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    _settle(args, proc.pid)
    update(False)
    if stopped:
        print(f"ablation: stopped ({signal.Signals(stopped[0]).name}); every job checkpointed: "
              "run the same command again to continue", file=sys.stderr)
        sys.exit(128 + stopped[0])
    if proc.returncode:
        print(f"ablation: the multirun exited with {proc.returncode}; run the same command "
              "again to continue", file=sys.stderr)
        sys.exit(1)


# ------------------------------------------------------------------ scoring

def eval_config(meaning: list[str], scenario: str, episodes: int, checkpoint: Path | None,
                policy: str = "checkpoint"):
    """The evaluate config of one scoring: the default task and reward, the checkpoint's
    meaning (action mapping, observation; rl.checkpoint), the test stream's first episodes."""
    from lunar_exp.config import compose

    over = [f"policy={policy}", *([f"checkpoint={checkpoint}"] if checkpoint else []), *meaning,
            f"scenario={scenario}", f"episodes={episodes}", f"seed={EVAL_SEED}", "media=false"]
    return compose(over, config_name="evaluate"), over


def _evaluate(overrides: list[str], out: str) -> None:
    import contextlib
    import io

    from lunar_exp.config import compose
    from lunar_exp.evaluate import evaluate

    with contextlib.redirect_stdout(io.StringIO()):      # its tables: in eval.md
        evaluate(compose([*overrides, "threads=1"], config_name="evaluate"), Path(out))


def scorings(args, runs: dict) -> dict:
    """(policy, scenario) -> (evaluate overrides, cache dir) of every scoring: the finished
    runs' best.pt and the baselines. A cache dir is named by the evaluation's config and the
    checkpoint's bytes: another checkpoint or setting is another dir, never a stale result."""
    from lunar_exp.results import config_hash
    from lunar_exp.rl import checkpoint as ckpt_io

    todo = {}
    for name, run in runs.items():
        best = run.best() if run.state == "finished" and not isinstance(run, Recorded) else None
        if best is None:
            continue
        meaning = ckpt_io.meaning_overrides(ckpt_io.load(best)["config"])
        digest = hashlib.sha256(best.read_bytes()).hexdigest()[:16]
        for sc, n in args.episodes.items():
            cfg, over = eval_config(meaning, sc, n, best)
            key = f"{name}_{sc}_{config_hash(cfg)}_{digest}"
            todo[name, sc] = (over, args.runs / "evals" / key)
    for b in BASELINES:
        if load_record(args, b) is not None:
            continue
        for sc, n in args.episodes.items():
            cfg, over = eval_config([], sc, n, None, policy=b)
            todo[b, sc] = (over, args.runs / "evals" / f"{b}_{sc}_{config_hash(cfg)}")
    return todo


def score(args, runs: dict) -> dict:
    """(policy, scenario) -> eval.json, each evaluated once (--jobs processes at a time)."""
    todo = scorings(args, runs)
    missing = [(over, d) for over, d in todo.values() if not (d / "eval.json").is_file()]
    if missing:
        print(f"ablation: {len(missing)} evaluations to run", flush=True)
    with executor(args.jobs) as pool:
        for f in [pool.submit(_evaluate, over, str(d)) for over, d in missing]:
            f.result()
    return {k: json.loads((d / "eval.json").read_text()) for k, (_, d) in todo.items()}


def episode_values(episodes: list[dict], limits) -> dict:
    """Per-episode values the metrics read (METRICS), each an array over the episodes."""
    from lunar_exp.task.metrics import peak_values

    return {**peak_values(episodes, limits), "return": np.array([e["return"] for e in episodes])}


def scores(ev: dict, limits) -> dict:
    """One evaluation's metrics (METRICS) and its test-episode hash."""
    from lunar_exp.analysis.paired import statistic

    v = episode_values(ev["episodes"], limits)
    out = {key: float(statistic(stat, v[value])) for key, _, value, stat, _, _ in METRICS}
    return {**out, "episodes": len(ev["episodes"]), "episodes_hash": ev["episodes_hash"]}


# ------------------------------------------------------------------ the records

# What a record keeps of a scored run: the training curve's periodic evaluations and, per
# scenario, the per-episode values the report reads (rounded to 6 significant digits: the
# report is always computed from the records, so it is the same in every checkout).
CURVE_KEYS = ("frames", "study_wall_s", "eval/return", "eval/success_rate", "eval/peak_lin_acc")
DIGITS = 6


def episode_columns() -> tuple[str, ...]:
    from lunar_exp.task.landing import PHASES

    return ("success", "peak_lin_acc", "peak_ang_acc", "return",
            *(f"phase/{ph}/{c}" for ph in PHASES
              for c in ("steps", *(k for k, _, _ in PHASE_COLUMNS[1:]))))


def records_dir(args) -> Path:
    return Path(args.out) / "runs"


def record_path(args, name: str) -> Path:
    return records_dir(args) / f"{name}.json"


@dataclass
class Recorded:
    """A run the study has recorded (OUT/runs/<run>.json, committed as it comes): finished
    or diverged, trained and scored, needing nothing of its run folder, which another checkout
    lacks. `live`: that folder as this checkout has it (its best.pt is what --ship copies)."""
    record: dict
    live: object

    @property
    def state(self) -> str:
        return self.record["run"]["state"]

    def rows(self) -> list[dict]:
        return self.record["curve"]

    def best(self) -> Path | None:
        return self.live.best() if self.live.state == "finished" else None


def _round(x):
    return x if isinstance(x, (bool, int)) or x is None else float(f"{float(x):.{DIGITS}g}")


def _scoring(ev: dict) -> dict:
    eps = ev["episodes"]
    return {"episodes_hash": ev["episodes_hash"], "episodes": len(eps),
            "values": {c: [_round(e[c]) for e in eps] for c in episode_columns()}}


def _baseline_config_hashes(args) -> dict:
    return dict(_eval_hashes(tuple(args.episodes.items())))


def _train_config_hash(args, arm: str, seed: int) -> str:
    return _train_hash(args.name, args.launcher, tuple(args.overrides), arm, seed)


@functools.lru_cache(maxsize=None)         # a study polls its runs' records while it trains
def _eval_hashes(episodes: tuple) -> tuple:
    from lunar_exp.results import config_hash

    return tuple((sc, config_hash(eval_config([], sc, n, None, policy=BASELINES[0])[0]))
                 for sc, n in episodes)


@functools.lru_cache(maxsize=None)
def _train_hash(name: str, launcher: str, overrides: tuple, arm: str, seed: int) -> str:
    from lunar_exp.results import config_hash

    return config_hash(train_config(argparse.Namespace(name=name, launcher=launcher,
                                                       overrides=list(overrides)), arm, seed))


def load_record(args, name: str) -> dict | None:
    """OUT/runs/NAME.json, or None; refused (one line) where it was made under another
    config than today's (conf changed since: the study would mix two formulations)."""
    path = record_path(args, name)
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except ValueError:
        refuse(f"{path}: not readable JSON; restore it from git or move it away")
    if name in BASELINES:
        now, key = _baseline_config_hashes(args), "eval_config_hashes"
    else:
        arm, seed = name.rsplit("-s", 1)
        now, key = _train_config_hash(args, arm, int(seed)), "train_config_hash"
    if record.get(key) != now:
        refuse(f"{path}: recorded under another config ({key} {record.get(key)}, today's "
               f"{now}): conf changed since; move {records_dir(args)} away to start the study "
               "again")
    return record


def record_new(args, runs: dict, evals: dict, command: str) -> None:
    """Records every run that has ended and the baselines, once scored, that are not recorded
    yet (each with the code revision it was recorded at)."""
    from lunar_exp.results import provenance, revision, write_json

    rev = revision()

    def write(name: str, data: dict) -> None:         # one line: data for the report, not prose
        write_json(record_path(args, name),
                   {"question": f"The ablation study {args.name}: the record of {name} (the "
                                "report is computed from its study's records)",
                    "part_of": "../report.json", **data}, provenance(command), indent=None)

    for name, run in runs.items():
        if isinstance(run, Recorded) or run.state not in ("finished", "diverged"):
            continue
        if run.state == "finished" and not all((name, sc) in evals for sc in args.episodes):
            continue
        arm, seed = name.rsplit("-s", 1)
        summary = run_summary(run)
        data = {"run": summary, "revision": rev,
                "train_config_hash": _train_config_hash(args, arm, int(seed)),
                "curve": [{k: _round(r[k]) for k in CURVE_KEYS if r.get(k) is not None}
                          for r in run.rows() if r.get("eval/return") is not None],
                "scorings": {sc: _scoring(evals[name, sc]) for sc in args.episodes}
                if summary["checkpoint"] else {}}
        write(name, data)
    for b in BASELINES:
        if load_record(args, b) is None and all((b, sc) in evals for sc in args.episodes):
            data = {"revision": rev, "eval_config_hashes": _baseline_config_hashes(args),
                    "scorings": {sc: _scoring(evals[b, sc]) for sc in args.episodes}}
            write(b, data)


def score_and_record(args, command: str, scoring: bool = True) -> tuple[dict, dict]:
    """Scores and records every ended run not recorded yet (and the baselines; not with
    scoring False), then rewrites OUT/state.json: -> (runs, evals from the records)."""
    from lunar_exp.config import compose

    if scoring:
        runs = runs_of(args)
        record_new(args, runs, score(args, runs), command)
    runs = runs_of(args)
    evals = recorded_evals(args, runs)
    write_state(args, state(args, runs, evals, compose([]).task.limits), command)
    return runs, evals


def recorded_evals(args, runs: dict) -> dict:
    """(policy, scenario) -> {"episodes_hash", "episodes": [per-episode values]} from the
    records of the finished runs and the baselines."""
    out = {}
    records = {n: r.record for n, r in runs.items()
               if isinstance(r, Recorded) and r.state == "finished"}
    records.update({b: rec for b in BASELINES if (rec := load_record(args, b)) is not None})
    for name, rec in records.items():
        for sc, scoring in rec["scorings"].items():
            cols = scoring["values"]
            out[name, sc] = {"episodes_hash": scoring["episodes_hash"],
                             "episodes": [dict(zip(cols, v)) for v in zip(*cols.values())]}
    return out


def revisions(runs: dict) -> dict:
    """Code revision -> the recorded runs recorded at it (one key: the study is of one revision)."""
    out = {}
    for n, r in runs.items():
        if isinstance(r, Recorded):
            out.setdefault(r.record["revision"], []).append(n)
    return out


# What trains, evaluates and records a run: a study's revisions are compared on these.
STUDY_CODE = ("lunar_exp", "conf", "experiments/ablation.py", "experiments/common.py")


def code_changes_between(revs: dict) -> dict:
    """For each recorded revision after the first: what differs from the first in STUDY_CODE
    (whitespace ignored), so a reader sees whether a study of several revisions trained and
    scored with one program; None for a pair git cannot compare here."""
    from lunar_exp.results import code_changes

    first, *others = list(revs) or [None]
    return {r: code_changes(first, r, STUDY_CODE) for r in others}


def _changes_text(changes: dict) -> str:
    """code_changes' files, grouped by kind: what changed in code first."""
    words = {"code": "code in", "comments": "comments or docstrings only in", "new": "new:",
             "deleted": "deleted:"}
    groups = {k: [f"{f} (+{a} -{d} lines)" for f, (a, d, kind) in changes.items() if kind == k]
              for k in words}
    return "; ".join(f"{words[k]} {', '.join(fs)}" for k, fs in groups.items() if fs)


def best_checkpoint(curve: list[dict]) -> dict:
    """Where best.pt was written (the periodic evaluation with the highest return, the first of
    equals, as the runner keeps it) and whether that was the run's last evaluation: a run whose
    best is its last may still have been improving when the budget ended."""
    evals = [r for r in curve if "eval/return" in r]
    if not evals:
        return {}
    best = max(range(len(evals)), key=lambda i: (evals[i]["eval/return"], -i))
    return {"best_at_frames": int(evals[best]["frames"]), "best_is_last": best == len(evals) - 1}


# ------------------------------------------------------------------ the state

def run_summary(run) -> dict:
    """A run folder's state, attempts, frames, training wall time and the checkpoint scored
    (its best.pt once finished)."""
    rows = run.rows()
    best = run.best() if run.state == "finished" else None
    return {"state": run.state, "attempts": len(run.attempts),
            "frames": rows[-1].get("frames") if rows else 0,
            "wall_time_s": round(run.wall_time_s(), 1),
            "checkpoint": _shown(best) if best else None}


def state(args, runs: dict, evals: dict | None = None, limits=None) -> dict:
    """Where the study stands: every run's state, attempts, frames, training wall time,
    the checkpoint scored and, once scored, its scores; the baselines' scores."""
    out = {"question": f"The ablation study {args.name}: where each run stands, its training "
                       "wall time and its scores", "study": identity(args), "runs": {},
           "baselines": {}}
    for name, run in runs.items():
        if isinstance(run, Recorded):
            r = {**run.record["run"], "recorded": _shown(record_path(args, name)),
                 "revision": run.record["revision"]}
        else:
            r = run_summary(run)
        if evals and all((name, sc) in evals for sc in args.episodes):
            r["scores"] = {sc: scores(evals[name, sc], limits) for sc in args.episodes}
        out["runs"][name] = r
    if evals:
        out["baselines"] = {b: {sc: scores(evals[b, sc], limits) for sc in args.episodes}
                            for b in BASELINES}
    return out


def write_state(args, data: dict, command: str) -> None:
    from experiments.common import write_json_result

    write_json_result(Path(args.out) / "state.json", data, command=command)


# ------------------------------------------------------------------ the report

def _mean_std(values) -> dict:
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            "n": int(len(v))}


def _cell(d: dict, fmt: str) -> str:
    return fmt.format(d["mean"]) if d["n"] == 1 else \
        f"{fmt.format(d['mean'])} ± {fmt.format(d['std'])}"


def check_hashes(args, evals: dict) -> dict:
    """scenario -> the one hash of its test episodes; refuses (exit 2) where a policy scored
    other episodes."""
    out = {}
    for sc in args.episodes:
        seen = {}
        for (name, s), ev in evals.items():
            if s == sc:
                seen.setdefault(ev["episodes_hash"], []).append(name)
        if len(seen) != 1:
            refuse(f"scenario {sc}: the policies scored different test episodes "
                   + "; ".join(f"{h}: {', '.join(sorted(n))}" for h, n in seen.items())
                   + "; not compared")
        out[sc] = next(iter(seen))
    return out


def per_arm(args, arms: dict, evals: dict, limits) -> dict:
    """arm -> scenario -> metric -> mean, std, n over its seeds and each seed's value."""
    out = {}
    for arm, names in arms.items():
        out[arm] = {}
        for sc in args.episodes:
            per_seed = {n: scores(evals[n, sc], limits) for n in names}
            out[arm][sc] = {key: {**_mean_std([v[key] for v in per_seed.values()]),
                                  "per_seed": {n: v[key] for n, v in per_seed.items()}}
                            for key, *_ in METRICS}
    return out


def _matrix(names, sc, value, evals, limits) -> np.ndarray:
    """(seeds, episodes) of one per-episode value: row n the named policy's test episodes."""
    return np.stack([episode_values(evals[n, sc]["episodes"], limits)[value] for n in names])


def paired(args, groups: dict, reference: list[str], evals: dict, limits) -> dict:
    """policy -> scenario -> metric -> its difference to the reference arm's seeds (policy −
    reference), the interval and the verdict."""
    from lunar_exp.analysis.paired import paired_bootstrap, verdict

    out = {}
    for policy, names in groups.items():
        if policy == REFERENCE:
            continue
        out[policy] = {}
        for k, sc in enumerate(args.episodes):
            out[policy][sc] = {}
            for j, (key, _, value, stat, higher, _) in enumerate(METRICS):
                d = paired_bootstrap(_matrix(names, sc, value, evals, limits),
                                     _matrix(reference, sc, value, evals, limits),
                                     stat, args.bootstrap, seed=1000 * k + j)
                out[policy][sc][key] = {**d, "verdict": verdict(d["low"], d["high"], higher)}
    return out


SOFTNESS = {"better": "softer", "worse": "harder", "not separable": "not separable"}


def against_controller(args, names: list[str], evals: dict, limits) -> dict:
    """Whether each of the reference arm's seeds lands at least MIN_SUCCESS of the test
    episodes and has a lower median episode-peak linear acceleration than the controller on the
    same episodes, on every scenario; with the seed's paired interval of that difference over
    the test episodes (softer, harder or not separable)."""
    from lunar_exp.analysis.paired import paired_bootstrap, verdict

    ctrl = {sc: scores(evals[CONTROLLER, sc], limits)["median_peak_lin"] for sc in args.episodes}
    per_seed = {}
    for n in names:
        per_seed[n] = {}
        for k, sc in enumerate(args.episodes):
            mine = scores(evals[n, sc], limits)
            d = paired_bootstrap(_matrix([n], sc, "peak_lin_acc", evals, limits),
                                 _matrix([CONTROLLER], sc, "peak_lin_acc", evals, limits),
                                 "median", args.bootstrap, seed=1000 * k + 1)
            per_seed[n][sc] = {"success": mine["success"],
                               "median_peak_lin": mine["median_peak_lin"],
                               "controller_median_peak_lin": ctrl[sc],
                               "difference": {**d, "verdict": SOFTNESS[
                                   verdict(d["low"], d["high"], higher_is_better=False)]},
                               "met": bool(mine["success"] >= MIN_SUCCESS and
                                           mine["median_peak_lin"] < ctrl[sc])}
    return {"criterion": f"success >= {MIN_SUCCESS} and median episode-peak linear acceleration "
                         f"below {CONTROLLER}'s, on every scenario, in every seed",
            "met": bool(names) and all(c["met"] for per in per_seed.values() for c in per.values()),
            "per_seed": per_seed}


def phases(args, groups: dict, evals: dict, control_dt: float) -> dict:
    """policy -> scenario -> phase -> share of episodes reaching it and, over those, the mean
    of each PHASE_COLUMNS entry: mean +- std over the policy's seeds."""
    from lunar_exp.task.landing import PHASES

    out = {}
    for policy, names in groups.items():
        out[policy] = {}
        for sc in args.episodes:
            out[policy][sc] = {}
            for ph in PHASES:
                per = {"reached": []} | {c: [] for c, _, _ in PHASE_COLUMNS}
                for n in names:
                    eps = evals[n, sc]["episodes"]
                    steps = np.array([e[f"phase/{ph}/steps"] for e in eps])
                    reached = steps > 0
                    per["reached"].append(reached.mean())
                    if not reached.any():
                        continue
                    per["duration_s"].append(steps[reached].mean() * control_dt)
                    for c, _, _ in PHASE_COLUMNS[1:]:
                        per[c].append(np.mean([e[f"phase/{ph}/{c}"]
                                               for e, r in zip(eps, reached) if r]))
                out[policy][sc][ph] = {c: _mean_std(v) for c, v in per.items() if v}
    return out


def _label(key: str, label: str, limits) -> str:
    return label.format(lin=limits.lin_acc.limit, ang=limits.ang_acc.limit)


def _series(rows, x: str, y: str):
    pts = [(r[x], r[y]) for r in rows if r.get(y) is not None and r.get(x) is not None]
    return np.array(pts, float).reshape(-1, 2)


def curves_figure(args, arms: dict, runs: dict, png: Path) -> None:
    """Periodic evaluation (validation episodes) of every arm against frames and training
    wall time: the mean over seeds, a band of +- one std (seeds on a common grid)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ys = (("eval/return", "periodic eval return"), ("eval/success_rate", "success rate"),
          ("eval/peak_lin_acc", "mean episode-peak lin acc (m/s^2)"))
    xs = (("frames", "frames", 1.0), ("study_wall_s", "training wall time (min)", 60.0))
    fig, axes = plt.subplots(len(xs), len(ys), figsize=(5 * len(ys), 3.6 * len(xs)), squeeze=False)
    for i, (xk, xl, unit) in enumerate(xs):
        for j, (yk, yl) in enumerate(ys):
            ax = axes[i][j]
            for c, (arm, names) in enumerate(arms.items()):
                series = [_series(runs[n].rows(), xk, yk) for n in names]
                series = [s for s in series if len(s)]
                if not series:
                    continue
                hi = min(s[-1, 0] for s in series)
                lo = max(s[0, 0] for s in series)
                grid = np.linspace(lo, hi, 50) if hi > lo else np.array([lo])
                y = np.stack([np.interp(grid, s[:, 0], s[:, 1]) for s in series])
                ax.plot(grid / unit, y.mean(0), color=f"C{c}", label=f"{arm} ({len(series)})")
                if len(series) > 1:
                    ax.fill_between(grid / unit, y.mean(0) - y.std(0), y.mean(0) + y.std(0),
                                    color=f"C{c}", alpha=0.2)
            ax.set_xlabel(xl)
            ax.set_title(yl, fontsize=10)
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def phases_figure(data: dict, scenario: str, png: Path) -> None:
    """Per phase, one bar per policy (mean over seeds, +- std) of each phase column."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lunar_exp.task.landing import PHASES

    policies = list(data)
    fig, axes = plt.subplots(1, len(PHASE_COLUMNS), figsize=(4 * len(PHASE_COLUMNS), 3.6))
    width = 0.8 / max(len(policies), 1)
    for ax, (col, label, _) in zip(axes, PHASE_COLUMNS):
        for k, p in enumerate(policies):
            cells = [data[p][scenario][ph].get(col, {"mean": 0.0, "std": 0.0}) for ph in PHASES]
            ax.bar(np.arange(len(PHASES)) + k * width, [c["mean"] for c in cells], width,
                   yerr=[c["std"] for c in cells], label=p, color=f"C{k}")
        ax.set_xticks(np.arange(len(PHASES)) + 0.4 - width / 2)
        ax.set_xticklabels([ph.replace("_", "\n") for ph in PHASES], fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"phases on {scenario} (mean over the episodes reaching each; +- std over seeds)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def _interval(d: dict, fmt: str) -> str:
    return f"{fmt.format(d['diff'])} [{fmt.format(d['low'])}, {fmt.format(d['high'])}]"


def summary_table(args, report: dict) -> list[str]:
    """The answer first: per arm and baseline, its difference to the reference in the median
    episode-peak linear acceleration with the verdict, and success where it separates."""
    head = "median_peak_lin"
    md = [f"## The answer: each arm against `{REFERENCE}`\n",
          f"Per scenario: arm − `{REFERENCE}` in the median episode-peak linear acceleration "
          "(m/s^2; positive: harder landings than "
          f"`{REFERENCE}`) with its 95 % paired interval and verdict, and the success rate's "
          "difference where it separates. The baselines' rows read the same way (a positive "
          f"difference: `{REFERENCE}` lands softer). Each verdict is one of 8 metrics x "
          f"{len(args.episodes)} scenarios per arm at 95 %, so about one or two per arm can "
          "look separable by chance: read this metric first. Every arm's return is scored "
          f"under `{REFERENCE}`'s reward, so a return verdict of an arm trained on another "
          "reward is not evidence against it.\n",
          "| arm | seeds | " + " | ".join(args.episodes) + " |",
          "|---" * (len(args.episodes) + 2) + "|"]
    rows = [(a, report["arms"][a][next(iter(args.episodes))]["success"]["n"], per)
            for a, per in report["paired"].items()]
    rows += [(b, "-", per) for b, per in report.get("paired_baselines", {}).items()]
    for name, seeds, per in rows:
        cells = []
        for sc in args.episodes:
            cell = f"{_interval(per[sc][head], '{:+.2f}')} {per[sc][head]['verdict']}"
            if per[sc]["success"]["verdict"] != "not separable":
                ok = per[sc]["success"]
                cell += f"; success {ok['diff']:+.2f} {ok['verdict']}"
            cells.append(cell)
        md.append(f"| {name} | {seeds} | " + " | ".join(cells) + " |")
    md.append("")
    return md


def markdown(args, report: dict, command: str, limits) -> str:
    labels = [_label(k, lab, limits) for k, lab, *_ in METRICS]
    head = "| policy | seeds | " + " | ".join(labels) + " |\n" + "|---" * (len(METRICS) + 2) + "|"
    md = [f"# Ablation study `{args.name}`: each arm against `{REFERENCE}` on the same test "
          "episodes\n",
          f"`{command}`. {len(report['arms'])} of {len(args.arms)} arms scored (what each "
          "changes: conf/ablation/, docs/ablation.md \"The arms\"); each run's `best.pt` "
          "(chosen on validation episodes) and the two baselines scored on the same test episodes of the test stream "
          f"(evaluation seed {EVAL_SEED}), under the default task and reward: "
          + ", ".join(f"{sc} {n} (hash `{report['episodes_hash'][sc]}`)"
                      for sc, n in args.episodes.items())
          + ". Episode peaks over the physics substeps; limits from conf/task. Method and "
          "what each column measures: docs/ablation.md (\"Metrics\", \"The paired "
          "comparison\").\n"]
    revs = report.get("revisions", {})
    md.append(("Every run recorded at revision " if len(revs) == 1 else
               "**Runs recorded at more than one revision**: ")
              + "; ".join(f"`{r}` ({len(n)} runs)" for r, n in revs.items())
              + " (the records: `runs/`, docs/ablation.md \"Records\").")
    if len(revs) > 1:
        first = next(iter(revs))
        md[-1] += " The code compared: " + ", ".join(STUDY_CODE) + " (whitespace aside)."
        for rev, changes in report.get("code_changes", {}).items():
            md[-1] += (f" From `{first}` to `{rev}`: "
                       + ("could not be compared in this checkout" if changes is None else
                          "nothing" if not changes else _changes_text(changes)) + ".")
        md[-1] += (" Each record's training config hash is checked against the one its arm "
                   "and seed resolve to today, so the runs trained under equal configs.")
    md[-1] += "\n"
    if report["missing"]:
        md.append(f"**Incomplete**: not finished yet: {', '.join(report['missing'])}.\n")
    if report["diverged"]:
        md.append(f"**Diverged** (not scored, not retried): {', '.join(report['diverged'])}.\n")
    md += summary_table(args, report)
    md.append("## Per arm (mean ± std over seeds)\n")
    for sc, n in args.episodes.items():
        md += [f"### {sc} ({n} episodes)\n", head]
        for b in BASELINES:
            s = report["baselines"][b][sc]
            md.append(f"| {b} | - | "
                      + " | ".join(fmt.format(s[k]) for k, _, _, _, _, fmt in METRICS) + " |")
        for arm, per in report["arms"].items():
            seeds = per[sc][METRICS[0][0]]["n"]
            md.append(f"| {arm} | {seeds} | "
                      + " | ".join(_cell(per[sc][k], fmt) for k, _, _, _, _, fmt in METRICS) + " |")
        md.append("")
    ac = report["against_controller"]
    md += [f"## `{REFERENCE}` against the controller, seed by seed\n",
           f"Criterion: {ac['criterion']}: **{'met' if ac['met'] else 'not met'}**.\n",
           "Per cell: success, median peak lin (the controller's); the seed − controller "
           "difference of the median with its 95 % paired interval over the test episodes.\n",
           "| run | " + " | ".join(f"{sc}: success, median peak lin (controller's)"
                                  for sc in args.episodes) + " |",
           "|---" * (len(args.episodes) + 1) + "|"]
    for name, per in ac["per_seed"].items():
        md.append(f"| {name} | " + " | ".join(
            f"{c['success']:.2f}, {c['median_peak_lin']:.2f} ({c['controller_median_peak_lin']:.2f})"
            f"{'' if c['met'] else ' **not met**'}; {_interval(c['difference'], '{:+.2f}')} "
            f"{c['difference']['verdict']}" for c in per.values()) + " |")
    md.append("")
    md.append(f"## Paired difference to `{REFERENCE}` (arm − {REFERENCE}; 95 % bootstrap "
              f"interval over the test episodes and the seeds, {args.bootstrap} replicates)\n")
    for sc in args.episodes:
        md += [f"### {sc}\n", "| arm | seeds | " + " | ".join(labels) + " |",
               "|---" * (len(METRICS) + 2) + "|"]
        for arm, per in report["paired"].items():
            seeds = report["arms"][arm][sc][METRICS[0][0]]["n"]
            md.append(f"| {arm} | {seeds} | " + " | ".join(
                f"{_interval(per[sc][k], fmt)} {per[sc][k]['verdict']}"
                for k, _, _, _, _, fmt in METRICS) + " |")
        md.append("")
    md += ["## Learning curves\n", "Periodic evaluation (validation episodes) against frames and "
           "training wall time; mean over seeds, band ± one std, each curve up to its arm's "
           "shortest seed. The return is each arm's own training reward, so it compares seeds "
           "of one arm, not arms of different rewards; wall time depends on what else the "
           "machine ran.\n",
           "![learning curves](learning_curves.png)\n",
           "## Phases (paper 3.1, 7.2)\n",
           "On the envelope's test episodes: the share reaching each phase and, over those, the "
           "mean per episode; mean ± std over seeds (every scenario in report.json).\n",
           "| policy | phase | reached | " + " | ".join(lab for _, lab, _ in PHASE_COLUMNS) + " |",
           "|---" * (len(PHASE_COLUMNS) + 3) + "|"]
    sc = "random" if "random" in args.episodes else next(iter(args.episodes))
    for policy, per in report["phases"].items():
        for ph, cells in per[sc].items():
            md.append(f"| {policy} | {ph} | {_cell(cells['reached'], '{:.2f}')} | " + " | ".join(
                _cell(cells[c], fmt) if c in cells else "-" for c, _, fmt in PHASE_COLUMNS) + " |")
    late = {}
    for name, r in report["runs"].items():
        if r.get("best_is_last"):
            late.setdefault(name.rsplit("-s", 1)[0], []).append(name)
    md += ["", "![phases](phases.png)\n", "## Training\n",
           "Each run's record is `runs/<run>.json`; `best.pt` is the periodic evaluation with the "
           "highest return under the arm's training reward. "
           + ("Runs whose best is their last evaluation, so that may still have been improving "
              "when the budget ended: " + "; ".join(f"{a}: {', '.join(n)}" for a, n in late.items())
              + "." if late else "No run's best is its last evaluation.") + "\n",
           "| run | attempts | frames | wall time (min) | best.pt at (frames) |",
           "|---|---|---|---|---|"]
    for name, r in report["runs"].items():
        at = ("-" if "best_at_frames" not in r else
              f"{r['best_at_frames']}{' (last)' if r['best_is_last'] else ''}")
        md.append(f"| {name} | {r['attempts']} | {r['frames']} | {r['wall_time_s'] / 60:.1f} | "
                  f"{at} |")
    return "\n".join(md) + "\n"


def wandb_summary(args, report: dict, out: Path, wandb_cfg) -> None:
    """The report's tables and figures, logged to one run in the study's wandb group."""
    import os

    if wandb_cfg.mode == "disabled":
        return
    os.environ["WANDB_MODE"] = wandb_cfg.mode            # as lunar_exp.rl.logger: no telemetry
    import wandb

    folder = args.runs / "report"
    folder.mkdir(parents=True, exist_ok=True)
    keys = [k for k, *_ in METRICS]
    arms = wandb.Table(columns=["scenario", "policy", "seeds", *keys, *(f"{k}_std" for k in keys)])
    for sc in args.episodes:
        for b in BASELINES:
            s = report["baselines"][b][sc]
            arms.add_data(sc, b, 0, *(s[k] for k in keys), *(0.0 for _ in keys))
        for arm, per in report["arms"].items():
            arms.add_data(sc, arm, per[sc][keys[0]]["n"], *(per[sc][k]["mean"] for k in keys),
                          *(per[sc][k]["std"] for k in keys))
    pairs = wandb.Table(columns=["scenario", "arm", "metric", "diff", "low", "high", "verdict"])
    for arm, per in {**report["paired"], **report["paired_baselines"]}.items():
        for sc in args.episodes:
            for k in keys:
                c = per[sc][k]
                pairs.add_data(sc, arm, k, c["diff"], c["low"], c["high"], c["verdict"])
    ctrl = wandb.Table(columns=["run", "scenario", "success", "median_peak_lin",
                                "controller_median_peak_lin", "diff", "low", "high", "verdict",
                                "met"])
    for name, per in report["against_controller"]["per_seed"].items():
        for sc, c in per.items():
            diff = c["difference"]
            ctrl.add_data(name, sc, c["success"], c["median_peak_lin"],
                          c["controller_median_peak_lin"], diff["diff"], diff["low"],
                          diff["high"], diff["verdict"], c["met"])
    ph = wandb.Table(columns=["scenario", "policy", "phase", "reached",
                              *(c for c, _, _ in PHASE_COLUMNS)])
    for policy, per in report["phases"].items():
        for sc, phases_ in per.items():
            for name, cells in phases_.items():
                ph.add_data(sc, policy, name, cells["reached"]["mean"],
                            *(cells[c]["mean"] if c in cells else None
                              for c, _, _ in PHASE_COLUMNS))
    run = wandb.init(project=wandb_cfg.project, entity=wandb_cfg.entity, mode=wandb_cfg.mode,
                     dir=str(folder), group=wandb_cfg.group or args.name, job_type="report",
                     name=f"{args.name}-report",
                     tags=["report", *args.arms], reinit="finish_previous",
                     config={"study": report["study"], "episodes_hash": report["episodes_hash"]})
    run.log({"arms": arms, "paired": pairs, "against_controller": ctrl, "phases": ph,
             "learning_curves": wandb.Image(str(out / "learning_curves.png")),
             "phases_figure": wandb.Image(str(out / "phases.png"))})
    run.summary["complete"] = not report["missing"]
    run.finish()


def report(args, runs: dict, evals: dict, command: str) -> dict:
    from experiments.common import write_result
    from lunar_exp.config import compose
    from lunar_exp.study import ENDED

    base = compose([])
    limits = base.task.limits
    finished = {n for n, r in runs.items() if isinstance(r, Recorded) and r.state == "finished"}
    arms = {a: [f.name for f in (run_folder(args, a, s) for s in args.seeds) if f.name in finished]
            for a in args.arms}
    if not arms[REFERENCE]:
        print(f"ablation: no finished run of {REFERENCE} yet: no report", file=sys.stderr)
        return {}
    arms = {a: names for a, names in arms.items() if names}
    hashes = check_hashes(args, {k: v for k, v in evals.items()
                                 if k[0] in finished or k[0] in BASELINES})
    data = state(args, runs, evals, limits)
    result = {"question": f"The ablation study {args.name}: what each part of the formulation "
                          f"buys, each arm against {REFERENCE} on the same test episodes",
              "study": identity(args), "reference": REFERENCE,
              "complete": all(r.state in ENDED for r in runs.values()),
              "missing": sorted(n for n, r in runs.items()
                                if n not in finished and r.state != "diverged"),
              "diverged": sorted(n for n, r in runs.items() if r.state == "diverged"),
              "limits": {"lin_acc": float(limits.lin_acc.limit),
                         "ang_acc": float(limits.ang_acc.limit)},
              "episodes_hash": hashes, "revisions": (revs := revisions(runs)),
              "code_changes": code_changes_between(revs),
              "runs": {n: {**r, **best_checkpoint(runs[n].rows())}
                       for n, r in data["runs"].items()},
              "baselines": data["baselines"],
              "arms": per_arm(args, arms, evals, limits),
              "paired": paired(args, arms, arms[REFERENCE], evals, limits),
              "paired_baselines": paired(args, {b: [b] for b in BASELINES},
                                         arms[REFERENCE], evals, limits),
              "against_controller": against_controller(args, arms[REFERENCE], evals, limits),
              "phases": phases(args, {**{b: [b] for b in BASELINES}, **arms}, evals,
                               float(base.env.control_timestep))}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    curves_figure(args, arms, runs, out / "learning_curves.png")
    phases_figure(result["phases"], "random" if "random" in args.episodes
                  else next(iter(args.episodes)), out / "phases.png")
    write_result("report", result, markdown(args, result, command, limits), out=out,
                 config=train_config(args, REFERENCE, args.seeds[0]), command=command)
    wandb_summary(args, result, out, train_config(args, REFERENCE, args.seeds[0]).wandb)
    return result


def ship_choice(report: dict, first: str) -> str:
    """The reference arm's seed to ship: of those landing at least MIN_SUCCESS of the first
    scenario's test episodes (all, if none does), the ones beating the controller on every
    scenario (against_controller; all, if none does), the lowest median episode-peak linear
    acceleration on the first scenario."""
    per = report["arms"][REFERENCE][first]
    success, median = per["success"]["per_seed"], per["median_peak_lin"]["per_seed"]
    landing = [n for n in success if success[n] >= MIN_SUCCESS] or list(success)
    met = report["against_controller"]["per_seed"]
    beating = [n for n in landing if all(c["met"] for c in met[n].values())]
    return min(beating or landing, key=lambda n: median[n])


def ship(args, report: dict, runs: dict, command: str, policies: Path = POLICIES) -> Path:
    """The reference arm's seed of ship_choice, its best.pt as policies/NAME.pt without the
    optimizer state, and policies/README.md naming it with its scores beside both baselines'."""
    from lunar_exp.results import provenance, write_markdown
    from lunar_exp.rl.checkpoint import policy_only

    first = next(iter(args.episodes))
    success = report["arms"][REFERENCE][first]["success"]["per_seed"]
    best = ship_choice(report, first)
    source = runs[best].best()
    if source is None:
        refuse(f"--ship {args.ship}: {best}'s best.pt is not under {args.runs} (the run was "
               "trained in another checkout); ship from the checkout that trained it")
    dst = policy_only(source, Path(policies) / f"{args.ship}.pt")
    rows = ["| scenario | success | median peak lin (m/s^2) | p95 peak lin | nominal's median | "
            f"{CONTROLLER}'s median |", "|---|---|---|---|---|---|"]
    for sc, n in args.episodes.items():
        mine = report["runs"][best]["scores"][sc]
        rows.append(f"| {sc} ({n}) | {mine['success']:.2f} | {mine['median_peak_lin']:.2f} | "
                    f"{mine['p95_peak_lin']:.2f} | "
                    f"{report['baselines']['nominal'][sc]['median_peak_lin']:.2f} | "
                    f"{report['baselines'][CONTROLLER][sc]['median_peak_lin']:.2f} |")
    text = (f"# Shipped policies\n\n`{dst.name}`: the default run, `{best}` of the ablation "
            f"study `{args.name}` (its `best.pt`, chosen on validation episodes; without the "
            "optimizer state: it evaluates, exports and renders, it does not resume). Of the "
            f"`{REFERENCE}` arm's seeds {', '.join(success)}, of those landing at least "
            f"{MIN_SUCCESS:.0%} of the {first} test episodes, the ones softer than the "
            f"controller on every scenario (if any), the one with the lowest median "
            f"episode-peak linear acceleration on {first}. On the study's test episodes "
            f"([report](../{_shown(args.out)}/report.md)):\n\n" + "\n".join(rows)
            + f"\n\n`python -m lunar_exp.evaluate checkpoint=policies/{dst.name} scenario=tc3 "
            f"episodes={args.episodes.get('tc3', 64)}` reproduces its tc3 row. The seed is "
            "chosen on these test episodes, so its row is the best of the arm's seeds, not a "
            "held-out estimate: the arm's mean over seeds (the report) is.\n")
    write_markdown(Path(policies) / "README.md", text, provenance(command))
    print(f"ablation: shipped {best} as {dst}")
    return dst


def main(argv=None) -> int:
    from lunar_exp.results import command_line
    from lunar_exp.study import ENDED

    this_checkout()
    args = parse(argv)
    command = command_line(None if argv is None else [__file__, *argv])
    check_configs(args)
    check_out(args)
    if not args.no_train:
        train(args, lambda scoring: score_and_record(args, command, scoring))
    runs, evals = score_and_record(args, command)
    result = report(args, runs, evals, command)
    if args.ship and result:
        ship(args, result, runs, command)
    diverged = [n for n, r in runs.items() if r.state == "diverged"]
    if diverged:
        print(f"ablation: diverged, not retried: {', '.join(diverged)}", file=sys.stderr)
    unfinished = [n for n, r in runs.items() if r.state not in ENDED]
    if unfinished:
        print(f"ablation: not finished: {', '.join(unfinished)}; run the same command again "
              "to continue them", file=sys.stderr)
        return 1
    return 0 if result else 1


if __name__ == "__main__":
    sys.exit(main())
