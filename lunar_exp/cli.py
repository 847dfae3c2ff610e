"""What the entry points do before Hydra starts a job: compose and validate the command
line's overrides, so that a malformed one is refused in one line (exit 2) before any run dir
is created or any simulation starts. Hydra's own errors (an unknown option, bad override
syntax) would otherwise exit 1 over several lines with a hint to set HYDRA_FULL_ERROR. A sweep
(-m) is checked job by job: each swept value once, the other overrides at their first value."""
from __future__ import annotations

import sys

# Hydra flags after which this check steps aside: nothing is composed (help, completion,
# version), or another config or search path is (-cn, -cd, -cp), or a recorded run (-r).
_LEAVE_TO_HYDRA = ("-h", "--help", "--hydra-help", "-sc", "--shell-completion", "--version",
                   "-cn", "--config-name", "-cd", "--config-dir", "-cp", "--config-path",
                   "-r", "--run", "--experimental-rerun")
# Hydra flags that take a value in the next argument.
_WITH_VALUE = ("-c", "--cfg", "-p", "--package", "-i", "--info")
MAX_CHECKED_JOBS = 64
# Keys a config no longer has -> what took their place (a `+key=` would otherwise be accepted
# and then ignored).
RENAMED = {"algo.frames_per_batch": "algo.rollout_length (steps per env per update; frames per "
                                    "batch = algo.rollout_length x algo.num_envs)"}
# Group options that moved to another group: group=option -> its new place.
MOVED = {f"reward={v}": f"variant={v} (it changes the {what}, not the reward)"
         for v, what in (("world_frame", "observation"), ("no_dr", "randomization"),
                         ("end_to_end", "action"))}


def refuse(message: str, code: int = 2):
    print(f"config error: {message}", file=sys.stderr)
    sys.exit(code)


def _one_line(exc: Exception) -> str:
    """Hydra's message with its hints (the available options, '+key' to append) on one line."""
    parts, options = [], []
    for raw in str(exc).strip().splitlines():
        line = raw.strip()
        if not line or "HYDRA_FULL_ERROR" in line:
            continue
        if line.startswith("Config search path"):
            break
        if raw.startswith("\t") and parts and parts[-1].startswith("Available options"):
            options.append(line)
            continue
        parts.append(line)
    if options:
        parts = [p + " " + ", ".join(options) if p.startswith("Available options") else p
                 for p in parts]
    return "; ".join(parts) if parts else type(exc).__name__


def _overrides(argv) -> list[str] | None:
    """The overrides of argv, or None where Hydra is asked for no job."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        flag = a.split("=")[0]
        if flag in _LEAVE_TO_HYDRA:
            return None
        if flag in _WITH_VALUE:
            skip = "=" not in a
            continue
        if a in ("-m", "--multirun", "--resolve"):
            continue
        if not a.startswith(("hydra.", "hydra/")):
            out.append(a)
    return out


def _jobs(overrides: list[str]) -> list[list[str]]:
    """One override list per job to check: the first value of every sweep, then each other
    value of each sweep on its own."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from hydra.core.override_parser.types import Glob

    from lunar_exp.config import CONF_DIR

    def swept(o) -> list[str]:
        if isinstance(o.value(), Glob):            # glob() of a group: over its option files
            group = CONF_DIR / o.key_or_group
            if not group.is_dir():
                raise ValueError("not a group")
            return o.value().filter(sorted(p.stem for p in group.glob("*.yaml")))
        return list(o.sweep_string_iterator())

    parsed = OverridesParser.create().parse_overrides(overrides)
    try:
        values = [[f"{o.get_key_element()}={v}" for v in swept(o)]
                  if o.is_sweep_override() else [o.input_line] for o in parsed]
    except Exception:  # noqa: BLE001 - interval() and a key's glob() expand only inside Hydra
        return []
    base = [v[0] for v in values]
    jobs = [base]
    for i, vs in enumerate(values):
        for v in vs[1:]:
            jobs.append(base[:i] + [v] + base[i + 1:])
    return jobs[:MAX_CHECKED_JOBS]


def _check_run_dir(argv) -> None:
    """A run dir given on the command line that already holds a run is refused before Hydra
    writes its notes (.hydra/, the job log) into it."""
    from pathlib import Path

    for a in argv:
        if a.startswith("hydra.run.dir="):
            d = Path(a.split("=", 1)[1])
            for old in ("metrics.jsonl", "checkpoints"):
                if (d / old).exists():
                    refuse(f"hydra.run.dir={d}: already holds a run ({old}); choose a new run "
                           "dir (resume=PATH continues a run into a new one)")


def expand_video_flag(argv) -> list[str]:
    """`video=true|false` -> `video.enabled=...`: video is a config group of settings
    (conf/video), whose value Hydra would otherwise read as an option name, and refuse."""
    out = []
    for a in argv:
        key, sep, value = a.partition("=")
        if sep and key.lstrip("+") == "video" and value.strip().lower() in ("true", "false"):
            a = f"video.enabled={value.strip().lower()}"
        out.append(a)
    return out


def precheck(config_name: str, argv=None, extra=None) -> None:
    """Exit 2 with one line unless the overrides in argv compose and validate. `extra`: a
    further check of the composed config (raising ConfigError)."""
    from lunar_exp.config import compose
    from lunar_exp.validate import ConfigError, validate

    argv = sys.argv[1:] if argv is None else argv
    overrides = _overrides(argv)
    if overrides is None:
        return
    if config_name == "config":
        _check_run_dir(argv)
    for a in overrides:
        key = a.split("=")[0].lstrip("+~")
        if key in RENAMED:
            refuse(f"{key}: no longer a key; use {RENAMED[key]}")
        if a.lstrip("+") in MOVED:
            refuse(f"{a}: no longer a reward option; use {MOVED[a.lstrip('+')]}")
    try:
        jobs = _jobs(overrides)
    except Exception as e:  # noqa: BLE001 - override syntax
        refuse(_one_line(e))
    for job in jobs:
        try:
            cfg = compose(job, config_name=config_name)
        except Exception as e:  # noqa: BLE001 - every composition failure is the user's input
            refuse(_one_line(e))
        try:
            validate(cfg, config_name)
            if extra is not None:
                extra(cfg)
        except ConfigError as e:
            refuse(str(e))
