"""What the entry points do before Hydra starts a job: compose and validate the command
line's overrides, so that a malformed one is refused in one line (exit 2) before any run dir
is created or any simulation starts. Hydra's own errors (an unknown option, bad override
syntax) would otherwise exit 1 over several lines with a hint to set HYDRA_FULL_ERROR. A sweep
(-m) is checked whole: every job, as Hydra's basic sweeper expands it (glob() included)."""
from __future__ import annotations

import sys

# Hydra flags after which this check steps aside: nothing is composed (help, completion,
# version), or another config or search path is (-cn, -cd, -cp), or a recorded run (-r).
_LEAVE_TO_HYDRA = ("-h", "--help", "--hydra-help", "-sc", "--shell-completion", "--version",
                   "-cn", "--config-name", "-cd", "--config-dir", "-cp", "--config-path",
                   "-r", "--run", "--experimental-rerun")
# Hydra flags that take a value in the next argument.
_WITH_VALUE = ("-c", "--cfg", "-p", "--package", "-i", "--info")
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


def _config_loader():
    """A config loader of conf/: what glob() sweeps list a group's options with."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path

    from lunar_exp.config import CONF_DIR

    return ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF_DIR)))


def _jobs(overrides: list[str], multirun: bool = True) -> list[list[str]]:
    """The override list of every job Hydra would run: the one job, or with -m every job of
    the sweep, expanded by Hydra's basic sweeper itself (the same jobs, in its order)."""
    import math

    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from lunar_exp.validate import MAX_SWEEP_JOBS

    parsed = OverridesParser.create(config_loader=_config_loader()).parse_overrides(overrides)
    sweeps = [o for o in parsed if o.is_sweep_override()]
    if not multirun:
        if sweeps:
            refuse(f"{sweeps[0].input_line}: a sweep; add -m (--multirun) to run one job per value")
        return [list(overrides)]
    sizes = {}
    for o in sweeps:
        if not o.is_discrete_sweep():
            refuse(f"{o.input_line}: Hydra's basic sweeper cannot expand an interval(); list "
                   "the values (a,b,c) or use range(start,stop,step)")
        n = sum(1 for _ in o.sweep_string_iterator())
        if n == 0:
            refuse(f"{o.input_line}: expands to no value" + (
                f" (glob() matches options of a config group: none of {o.key_or_group} matches)"
                if o.value_type.name == "GLOB_CHOICE_SWEEP" else ""))
        sizes[o.get_key_element()] = n          # a key swept twice: the later sweep, as Hydra
    count = math.prod(sizes.values())
    if count > MAX_SWEEP_JOBS:
        refuse(f"{' '.join(o.input_line for o in sweeps)}: {count} jobs; at most "
               f"{MAX_SWEEP_JOBS} in one sweep")
    return BasicSweeper.split_arguments(parsed, None)[0]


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


def _check_writable(config_name: str, argv, multirun: bool) -> None:
    """The dir Hydra will make for the run (hydra.run.dir, or with -m hydra.sweep.dir: the
    command line's or the config's, up to its first ${...}) can be made: a probe dir is made
    and removed in its nearest existing parent, so a read-only or full filesystem, a path
    under a file or under /proc is refused here, before Hydra writes anything."""
    import os
    import tempfile
    from pathlib import Path

    from omegaconf import OmegaConf

    from lunar_exp.config import CONF_DIR

    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    given = [a.split("=", 1)[1] for a in argv if a.startswith(key + "=")]
    template = given[-1] if given else \
        OmegaConf.select(OmegaConf.load(CONF_DIR / f"{config_name}.yaml"), key, default="")
    target = Path(str(template).split("${")[0] or ".")
    parent = target
    while not os.path.lexists(parent) and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        refuse(f"{key}={template}: {parent} is a file, not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".lunar_exp-probe-", dir=parent))
    except OSError as e:
        refuse(f"{key}={template}: cannot make a run dir in {parent} ({e.strerror})")


def ignore_file_size_signal() -> None:
    """A write past a file-size limit (ulimit -f) fails with EFBIG, reported in one line like
    any failed write, instead of SIGXFSZ killing the process with a core dump."""
    import signal

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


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


def precheck(config_name: str, argv=None, extra=None, run_dir: bool = True) -> None:
    """Exit 2 with one line unless the overrides in argv compose and validate (and, with
    run_dir, Hydra can make the run dir). `extra`: a further check of the composed config
    (raising ConfigError)."""
    from lunar_exp.config import compose
    from lunar_exp.validate import ConfigError, validate

    argv = sys.argv[1:] if argv is None else argv
    overrides = _overrides(argv)
    if overrides is None:
        return
    multirun = any(a in ("-m", "--multirun") for a in argv)
    if config_name == "config":
        _check_run_dir(argv)
    for a in overrides:
        key = a.split("=")[0].lstrip("+~")
        if key in RENAMED:
            refuse(f"{key}: no longer a key; use {RENAMED[key]}")
        if a.lstrip("+") in MOVED:
            refuse(f"{a}: no longer a reward option; use {MOVED[a.lstrip('+')]}")
    try:
        jobs = _jobs(overrides, multirun)
    except Exception as e:  # noqa: BLE001 - override syntax
        refuse(_one_line(e))
    for job in jobs:               # every job (compose() composes each set of groups once)
        try:
            cfg = compose(job, config_name=config_name)
        except Exception as e:  # noqa: BLE001 - every composition failure is the user's input
            refuse(_one_line(e))
        try:
            validate(cfg, config_name)
            if extra is not None:
                extra(cfg)
        except ConfigError as e:
            refuse(str(e) if len(jobs) == 1 else f"{str(e)} (sweep job {' '.join(job)})")
    if run_dir:
        _check_writable(config_name, argv, multirun)
