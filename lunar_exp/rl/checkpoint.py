"""Checkpoints that reproduce: the algorithm's name and state (weights, optimizer, normalizer
statistics inside the modules' state dicts), resolved config, git revision and the observation
layout they were trained on. Writes are atomic (temp file + rename); loading reads tensors and
plain data only (no pickled code runs) and refuses a checkpoint of another layout."""
from __future__ import annotations

import hashlib
import io
import json
import subprocess
from pathlib import Path

import torch
from omegaconf import OmegaConf

from lunar_exp.rundir import WriteError, atomic_write
from lunar_exp.task.observations import layout_of

# 2: {"algorithm", "state"}; 1 (read as PPO): "actor", "critic", "optimizer" at the top.
FORMAT = 2
READABLE = (1, 2)
# What gives a policy's numbers their meaning besides the robot: a checkpoint is refused under
# other values of these (observation frame and contact threshold, action mapping, timing).
MEANING = ("task.observation.frame", "task.observation.contact_force_threshold",
           "task.observation.extra",
           "task.action.residual", "task.action.scale_deg", "task.action.base",
           "task.action.space", "env.control_timestep", "env.physics_timestep")
# The value a checkpoint from before a key existed was trained with (checkpoint.upgrade).
LEGACY_DEFAULTS = {"task.action.base": "nominal", "task.action.space": "joints",
                   "task.observation.extra": [], "algo.critic_inputs": "observation",
                   "algo.matmul_dtype": "float32", "robot.leg.foot_shape": "cylinder",
                   "robot.leg.hip_pitch_offset": 0.0, "env.soil.interface_friction": 1.0,
                   "env.solver.impratio": 1.0}
GAIN_RANGES = ("stiffness_factor", "damping_factor", "extension_range")   # task.action.gains


def git_revision() -> str:
    try:
        root = Path(__file__).resolve().parents[2]
        rev = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return (rev + ("-dirty" if dirty else "")) or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def robot_signature(cfg) -> str:
    """Hash of the robot config: a policy trained on one robot is refused on another."""
    blob = json.dumps(OmegaConf.to_container(cfg.robot, resolve=True), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def atomic_save(obj, path: Path) -> None:
    """obj serialized in memory, then written by rundir.atomic_write (NAME.pt.XXXX.tmp, the
    pattern rundir.clean_partial removes after a killed write): a full disk or a file-size
    limit is a WriteError naming the file, not torch's writer error, and the previous file
    stays."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise WriteError(path.parent, e) from None
    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write(path, buf.getbuffer())


class CheckpointError(ValueError):
    pass


def _non_finite(tree, path="") -> str | None:
    """The first floating tensor (by key path) with a NaN or inf, else None."""
    if isinstance(tree, torch.Tensor):
        return path if tree.is_floating_point() and not torch.isfinite(tree).all() else None
    if isinstance(tree, dict):
        items = tree.items()
    elif isinstance(tree, (list, tuple)):
        items = enumerate(tree)
    else:
        return None
    for k, v in items:
        bad = _non_finite(v, f"{path}.{k}" if path else str(k))
        if bad:
            return bad
    return None


def save(path, *, cfg, algorithm, frames: int, iteration: int, extra=None,
         revision: str | None = None):
    """revision: the git revision of the code that trained (read when the run started; the
    tree may have moved on since). A state with a non-finite tensor is never written."""
    state = algorithm.state_dict()
    bad = _non_finite(state)
    if bad:
        raise CheckpointError(f"checkpoint {path}: not written, {bad} is not finite")
    atomic_save({
        "format": FORMAT,
        "algorithm": algorithm.name,
        "state": state,
        "frames": int(frames),
        "iteration": int(iteration),
        "config": OmegaConf.to_container(cfg, resolve=True),
        "git_revision": revision or git_revision(),
        "observations": layout_of(cfg.task.observation).sizes,
        "robot_signature": robot_signature(cfg),
        "extra": extra or {},
    }, path)


def load(path, cfg=None) -> dict:
    """Read and validate a checkpoint; with cfg, also check it fits this config's robot."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path}: no such file")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - any unpickling failure means a corrupt or foreign file
        msg = str(e).strip().splitlines()[0] if str(e).strip() else ""
        raise CheckpointError(f"checkpoint {path}: unreadable as a lunar_exp checkpoint "
                              f"({type(e).__name__}: {msg[:200]})") from None
    fmt = ckpt.get("format") if isinstance(ckpt, dict) else None
    if isinstance(fmt, bool) or fmt not in READABLE:
        raise CheckpointError(f"checkpoint {path}: not a lunar_exp checkpoint of format "
                              f"{' or '.join(map(str, READABLE))}")
    _check_fields(ckpt, FIELDS_V1 if fmt == 1 else {"config": dict}, path)
    ckpt = upgrade(ckpt)
    _check_fields(ckpt, FIELDS, path)
    ours = layout_of(OmegaConf.create(ckpt["config"]["task"]["observation"])).sizes
    if ckpt["observations"] != ours:
        raise CheckpointError(f"checkpoint {path}: trained on observations {ckpt['observations']}, "
                              f"this code has {ours} for its config")
    if ckpt["algorithm"] != ckpt["config"]["algo"]["name"]:
        raise CheckpointError(f"checkpoint {path}: algorithm {ckpt['algorithm']!r} does not match "
                              f"its config's algo.name")
    # The robot it was trained on, from its (upgraded) config: a robot key added since, at
    # the value it was trained with, leaves it the same robot.
    trained_on = robot_signature(OmegaConf.create({"robot": ckpt["config"]["robot"]}))
    if cfg is not None and trained_on != robot_signature(cfg):
        raise CheckpointError(f"checkpoint {path}: trained on another robot config "
                              "(robot.* differs); use the checkpoint's own config")
    if cfg is not None:
        for key in _meaning_keys(ckpt["config"]):
            mine = OmegaConf.select(cfg, key)
            theirs = _select(ckpt["config"], key)
            mine = OmegaConf.to_container(mine, resolve=True) if OmegaConf.is_config(mine) else mine
            if mine != theirs:
                raise CheckpointError(f"checkpoint {path}: trained with {key}={theirs}, this "
                                      f"config has {mine}; pass {key}={theirs} to use it")
    return ckpt


# What a checkpoint holds, by type (read by a schema: a file missing one, or holding another
# type, is refused in one line naming the key, before anything runs).
FIELDS = {"format": int, "algorithm": str, "state": dict, "frames": int, "iteration": int,
          "config": dict, "observations": dict, "robot_signature": str, "extra": dict}
FIELDS_V1 = {"actor": dict, "critic": dict, "config": dict}
_CONFIG_FIELDS = ("algo", "task", "robot")        # config subtrees every reader indexes


def _check_fields(ckpt: dict, fields: dict, path) -> None:
    for key, kind in fields.items():
        value = ckpt.get(key)
        if value is None or not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            what = "missing" if value is None else f"a {type(value).__name__}"
            raise CheckpointError(f"checkpoint {path}: {key!r} is {what}, not a {kind.__name__}; "
                                  "not a lunar_exp checkpoint (or a damaged one)")
    if "config" in fields:
        for key in _CONFIG_FIELDS:
            if not isinstance(ckpt["config"].get(key), dict):
                raise CheckpointError(f"checkpoint {path}: its config has no {key!r} mapping")


def load_state(algorithm, ckpt: dict, path, with_optimizer: bool = True) -> None:
    """The checkpoint's state into `algorithm`; networks of another shape than its config
    builds are refused in one line."""
    try:
        algorithm.load_state_dict(ckpt["state"], with_optimizer=with_optimizer)
    except (RuntimeError, KeyError, ValueError, TypeError) as e:
        lines = [l.strip() for l in str(e).strip().splitlines() if l.strip()] or [type(e).__name__]
        first = next((l for l in lines if "size mismatch" in l or "Missing key" in l), lines[0])
        raise CheckpointError(f"checkpoint {path}: its state does not fit the networks its "
                              f"config builds ({first[:200]})") from None


def upgrade(ckpt: dict) -> dict:
    """A checkpoint of any READABLE format -> the current one, in one place: format 1's
    top-level networks go under "state", and config keys added since it was written get the
    value it was trained with (LEGACY_DEFAULTS), so readers index ckpt["config"] directly."""
    if ckpt["format"] == 1:
        state = {k: ckpt.pop(k, None) for k in ("actor", "critic", "optimizer")}
        ckpt.update(algorithm="ppo", state=state, format=FORMAT)
    ckpt.setdefault("extra", {})
    for key, value in LEGACY_DEFAULTS.items():
        *parents, leaf = key.split(".")
        node = ckpt["config"]
        for part in parents:
            node = node.setdefault(part, {})
        node.setdefault(leaf, value)
    return ckpt


def _meaning_keys(config: dict) -> tuple[str, ...]:
    """MEANING, on base=impedance the controller's gains (a residual about the classical
    controller, or a modulation of its gains, means something only with them) and on
    space=gains what the action's range spans."""
    from lunar_exp.task.control import GAINS

    based = _select(config, "task.action.base") == "impedance"
    gains = _select(config, "task.action.space") == "gains"
    return MEANING + (tuple(f"controller.{g}" for g in GAINS) if based else ()) \
        + (tuple(f"task.action.gains.{r}" for r in GAIN_RANGES) if gains else ())


def is_meaning_key(key: str) -> bool:
    """Whether an override of `key` can change what a checkpoint's actions mean (a study passes
    such overrides on to the checkpoint's evaluation)."""
    key = key.lstrip("+")
    return key in MEANING or key.startswith(("controller.", "task.action.gains."))


def meaning_overrides(config: dict) -> list[str]:
    """A checkpoint's config -> the Hydra overrides of what gives its actions their meaning
    (`_meaning_keys`): an env built with them is one the policy was trained for."""
    out = []
    for key in _meaning_keys(config):
        value = _select(config, key)
        if value is not None:
            out.append(f"{key}={str(value).lower() if isinstance(value, bool) else value}")
    return out


def with_meaning(overrides) -> list[str]:
    """overrides and, where one of them is `checkpoint=PATH` naming a readable checkpoint, that
    checkpoint's meaning (meaning_overrides) for every key they leave unset: a checkpoint runs
    on the action mapping it was trained with (a residual about its own controller gains after
    a retune) unless the caller names another value, which `load` then refuses in one line. An
    unreadable PATH is left to the checks that report it."""
    overrides = [str(o) for o in overrides]
    paths = [o.split("=", 1)[1] for o in overrides if o.startswith("checkpoint=")]
    if not paths or not Path(paths[-1]).is_file():
        return overrides
    try:
        ckpt = load(paths[-1])
    except CheckpointError:
        return overrides
    given = {o.split("=", 1)[0].lstrip("+~") for o in overrides}
    return overrides + [m for m in meaning_overrides(ckpt["config"])
                        if m.split("=", 1)[0] not in given]


def _select(tree: dict, key: str):
    for part in key.split("."):
        tree = tree.get(part) if isinstance(tree, dict) else None
    return tree


def policy_only(src, dst) -> Path:
    """Write src as a policy checkpoint at dst: the same file without the optimizer state (a
    third of the size), for shipping a trained policy. It evaluates, exports and renders like
    any checkpoint; resuming training from it is refused. An existing dst is never replaced."""
    ckpt = load(src)
    ckpt["state"] = {k: v for k, v in ckpt["state"].items() if k != "optimizer"}
    ckpt["extra"] = {**ckpt.get("extra", {}), "policy_only": True, "source": str(src)}
    dst = Path(dst)
    if dst.exists():
        raise CheckpointError(f"checkpoint {dst}: already exists; not replaced")
    dst.parent.mkdir(parents=True, exist_ok=True)
    atomic_save(ckpt, dst)
    return dst

