"""Shared by the experiment scripts: policies by name, scenario randomization."""
from __future__ import annotations

from pathlib import Path

from lunar_exp.config import compose

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "experiments" / "results"


def policies(checkpoint: str | None) -> dict:
    """name -> policy module: always the nominal posture, plus a checkpoint when given."""
    from lunar_exp.evaluate import load_policy

    out = {"nominal": load_policy(compose(["policy=nominal"], config_name="evaluate"))[0]}
    if checkpoint:
        cfg = compose(["policy=checkpoint", f"checkpoint={checkpoint}"], config_name="evaluate")
        out["learned"] = load_policy(cfg)[0]
    return out
