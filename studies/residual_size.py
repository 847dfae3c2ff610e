"""How much does the learned residual change the classical controller's action?

A checkpoint trained with `task.action.base=impedance` adds its action `a` to the controller's
`a_ctrl(o)` and the sum is clipped to [-1, 1] (lunar_exp.task.landing.action_map). On fixed
evaluation episodes (evaluation stream seed 0), over the control steps from the first foot
contact to `--steps` after the start: the mean and 95th percentile of |a| per joint (in action
units and in degrees: task.action.scale_deg per unit), and the share of joint actions at the
clip, for the controller's own action and for the sum.

Run: python -m studies.residual_size [--checkpoint policies/residual_rollout32k.pt]
       [--scenarios random,tc3] [--episodes 64] [--steps 60] [--out DIR]
Writes studies/results/residual_size.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from experiments.common import policy_overrides, write_result
from lunar_exp.config import compose
from studies.common import add_output_options


def measure(checkpoint: str, scenario: str, episodes: int, steps: int) -> dict:
    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.evaluate import load_policy

    cfg = compose([*policy_overrides(checkpoint), f"scenario={scenario}"],
                  config_name="evaluate")
    if cfg.task.action.get("base", "nominal") != "impedance" or not cfg.task.action.residual:
        raise SystemExit(f"{checkpoint}: not a residual about the controller")
    policy, _ = load_policy(cfg)
    env = make_env(cfg, episodes, seed=0, randomization=scenario_randomization(cfg),
                   purpose="eval")
    logic, td = env.logic, env.reset()
    residual, ctrl_sat, sum_sat = [], [], []
    for _ in range(steps):
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            td = policy(td)
        a = td["action"].numpy().astype(np.float64)
        rows = logic.touched.copy()                  # envs whose feet have touched down
        if rows.any():
            ctrl = logic.applied_action(np.zeros_like(a))    # the base law's own action
            total = logic.applied_action(a)
            residual.append(np.abs(a[rows]).ravel())
            ctrl_sat.append((np.abs(ctrl[rows]) >= 1.0 - 1e-9).ravel())
            sum_sat.append((np.abs(total[rows]) >= 1.0 - 1e-9).ravel())
        td = step_mdp(env.step(td))
    env.close()
    r = np.concatenate(residual)
    deg = float(cfg.task.action.scale_deg)
    return {"mean_abs": float(r.mean()), "p95_abs": float(np.quantile(r, 0.95)),
            "mean_abs_deg": float(r.mean() * deg), "p95_abs_deg": float(np.quantile(r, 0.95) * deg),
            "controller_saturated": float(np.concatenate(ctrl_sat).mean()),
            "sum_saturated": float(np.concatenate(sum_sat).mean())}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default="policies/residual_rollout32k.pt")
    p.add_argument("--scenarios", default="random,tc3")
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--steps", type=int, default=60, help="control steps from the start (1.2 s)")
    add_output_options(p)
    args = p.parse_args(argv)
    rows = {sc: measure(args.checkpoint, sc, args.episodes, args.steps)
            for sc in args.scenarios.split(",")}
    md = ["# The learned residual's size", "",
          f"`python -m studies.residual_size --checkpoint {args.checkpoint} --scenarios "
          f"{args.scenarios} --episodes {args.episodes} --steps {args.steps}`: joint actions from "
          "the first foot contact to the step limit, evaluation seed 0.", "",
          "| scenario | mean abs residual (deg) | p95 (deg) | controller at the clip | sum at the clip |",
          "|---|---|---|---|---|"]
    for sc, r in rows.items():
        md.append(f"| {sc} | {r['mean_abs']:.3f} ({r['mean_abs_deg']:.1f}) | {r['p95_abs']:.3f} "
                  f"({r['p95_abs_deg']:.1f}) | {r['controller_saturated']:.3f} | "
                  f"{r['sum_saturated']:.3f} |")
    write_result("residual_size", {"checkpoint": args.checkpoint, "episodes": args.episodes,
                                   "steps": args.steps, "scenarios": rows}, md, out=args.out)


if __name__ == "__main__":
    main()
