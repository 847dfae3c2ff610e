"""python -m lunar_exp.evaluate checkpoint=PATH | policy=nominal  scenario=tc1|tc2|tc3|random

Scores a policy on a scenario with a deterministic policy; writes eval.json (summary and every
episode) and eval.md (the paper's 7.2 metrics) into the run dir."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from lunar_exp import jsonio
from lunar_exp.config import CONF_DIR
from lunar_exp.rundir import new_path, write_new
from lunar_exp.validate import ConfigError, check_checkpoint, validate

MAX_BATCH = 64


def load_policy(cfg):
    """-> (policy module, description)."""
    from lunar_exp.rl.policies import NominalPolicy, checkpoint_policy

    if cfg.policy == "nominal":
        return NominalPolicy(), "nominal (zero residual)"
    _, policy, desc = checkpoint_policy(cfg.checkpoint, cfg)
    return policy, desc


def evaluate(cfg, out_dir: Path) -> dict:
    import torch

    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.rl.policies import evaluate_policy
    from lunar_exp.task.metrics import summarize

    torch.set_num_threads(cfg.threads)
    policy, desc = load_policy(cfg)
    rand = scenario_randomization(cfg)
    episodes, rounds = [], math.ceil(cfg.episodes / MAX_BATCH)
    for r in range(rounds):
        n = min(MAX_BATCH, cfg.episodes - r * MAX_BATCH)
        # Episode i of an evaluation is stream i of (seed, "eval"), whatever the round size.
        env = make_env(cfg, n, seed=cfg.seed, randomization=rand, purpose="eval",
                       first_stream=r * MAX_BATCH)
        episodes += evaluate_policy(env, policy, n, int(cfg.env.episode_steps))
        env.close()
    summary = summarize(episodes)
    result = {"policy": desc, "scenario": cfg.scenario.name,
              "scenario_description": cfg.scenario.description, "seed": cfg.seed,
              "summary": summary, "episodes": episodes}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_new(out_dir / "eval.json", jsonio.dumps(result, indent=2))
    write_new(out_dir / "eval.md", markdown(result))
    if cfg.export and cfg.policy == "checkpoint":
        from lunar_exp.rl.export import export_actor

        export_actor(policy, new_path(out_dir / "actor.pt"))
    print(markdown(result))
    print(f"results in {out_dir} (eval.json: summary and every episode; eval.md: this table)")
    return result


def markdown(result: dict, columns: dict | None = None) -> str:
    """A metrics table; `columns` maps column title -> summary (default: this result)."""
    from lunar_exp.task.metrics import METRICS

    columns = columns or {result["policy"]: result["summary"]}
    head = "| metric | " + " | ".join(columns) + " |"
    rows = [head, "|---|" + "---|" * len(columns)]
    for key, label, fmt in (("episodes", "episodes", "{:.0f}"), *METRICS):
        rows.append(f"| {label} | " + " | ".join(
            fmt.format(s[key]) if s.get(key) is not None else "-" for s in columns.values()) + " |")
    causes = sorted({k for s in columns.values() for k in s if k.startswith("cause/")})
    for c in causes:
        rows.append(f"| ends by {c[6:]} | " + " | ".join(f"{s.get(c, 0):.2f}" for s in columns.values()) + " |")
    # The reward budget: each term's mean sum per episode (what the policy trades for what).
    terms = sorted({k for s in columns.values() for k in s if k.startswith("terms/")})
    for t in terms:
        rows.append(f"| reward term {t[6:]} (per episode) | " + " | ".join(
            f"{s[t]:.2f}" if s.get(t) is not None else "-" for s in columns.values()) + " |")
    title = f"Scenario `{result['scenario']}`: {result['scenario_description']}"
    return f"{title}\n\n" + "\n".join(rows) + "\n"


def check(cfg) -> None:
    """The evaluate-only keys (validate() checks the rest)."""
    if cfg.policy not in ("checkpoint", "nominal"):
        raise ConfigError(f"policy={cfg.policy!r}: allowed ['checkpoint', 'nominal']")
    if cfg.policy == "checkpoint":
        if not isinstance(cfg.checkpoint, str) or not cfg.checkpoint:
            raise ConfigError("checkpoint: required with policy=checkpoint (or policy=nominal)")
        check_checkpoint(cfg.checkpoint, cfg, "checkpoint")
    if not isinstance(cfg.episodes, int) or not 1 <= cfg.episodes <= 100_000:
        raise ConfigError(f"episodes={cfg.episodes}: must be an integer in [1, 100000]")


def main() -> None:
    """The console entry point (lunar-evaluate, python -m lunar_exp.evaluate)."""
    from lunar_exp.cli import precheck

    precheck("evaluate", extra=check)
    _hydra_main()


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        validate(cfg)
        check(cfg)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)
    evaluate(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
