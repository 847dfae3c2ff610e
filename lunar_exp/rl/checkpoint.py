"""Checkpoints that reproduce: weights, optimizer, normalizer statistics (inside the modules'
state dicts), resolved config, git revision and the observation layout they were trained on.
Writes are atomic (temp file + rename); loading refuses a checkpoint of another layout."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import tempfile
from pathlib import Path

import torch
from omegaconf import OmegaConf

from lunar_exp.task.landing import OBSERVATIONS

FORMAT = 1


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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    os.close(fd)
    try:
        torch.save(obj, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save(path, *, cfg, actor, critic, optimizer, frames: int, iteration: int, extra=None,
         revision: str | None = None):
    """revision: the git revision of the code that trained (read when the run started; the
    tree may have moved on since)."""
    atomic_save({
        "format": FORMAT,
        "actor": actor.state_dict(),
        "critic": critic.state_dict(),
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "frames": int(frames),
        "iteration": int(iteration),
        "config": OmegaConf.to_container(cfg, resolve=True),
        "git_revision": revision or git_revision(),
        "observations": dict(OBSERVATIONS),
        "robot_signature": robot_signature(cfg),
        "extra": extra or {},
    }, path)


class CheckpointError(ValueError):
    pass


def load(path, cfg=None) -> dict:
    """Read and validate a checkpoint; with cfg, also check it fits this config's robot."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path}: no such file")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - any unpickling failure means a corrupt file
        raise CheckpointError(f"checkpoint {path}: unreadable ({type(e).__name__}: {e})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a lunar_exp checkpoint of format {FORMAT}")
    if ckpt["observations"] != dict(OBSERVATIONS):
        raise CheckpointError(f"checkpoint {path}: trained on observations {ckpt['observations']}, "
                              f"this code has {dict(OBSERVATIONS)}")
    if cfg is not None and ckpt["robot_signature"] != robot_signature(cfg):
        raise CheckpointError(f"checkpoint {path}: trained on another robot config "
                              "(robot.* differs); use the checkpoint's own config")
    return ckpt
