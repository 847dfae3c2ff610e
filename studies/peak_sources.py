"""Where the episode peaks come from: the same evaluation episodes under changes of the
physics step, the foot's ankle, the soil's damping and the window the peaks are taken over,
and one more classical candidate, a stroke-scheduled force law (docs/formulation.md "Where
the peaks come from").

Each variant scores the nominal posture and the impedance controller (conf/controller) on the
first `--episodes` evaluation episodes of the envelope (eval seed stream, as lunar_exp.evaluate
draws them), and the stroke-scheduled law below on the unchanged physics.

Stroke-scheduled force law (a candidate baseline, not tuned): the constant deceleration that
stops the body's descent speed v at the clearance c_stop, a* = v^2 / (2 (c - c_stop)), plus a
clearance and speed feedback, asked of the legs in contact as a force
F = m_hat (g + a_cmd) / 4 each (corner leveling added), turned into joint torques
tau = -J^T F through the foot-height Jacobian J and into PD targets
q* = q + (tau + (1 - eta) Kd qdot) / Kp on the motor coordinates (the knee motor drives hip +
knee pitch). Legs in the air keep the impedance controller's retraction (velocity matching).

Run: python -m studies.peak_sources [--episodes 64] [--variants NAME,...] [--out DIR]
Writes studies/results/peak_sources.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
import torch
from tensordict.nn import TensorDictModule

from experiments.common import write_result
from lunar_exp.config import compose
from lunar_exp.sim.model import build_model
from lunar_exp.rl.models import OBS_KEY
from lunar_exp.sim import names as N
from lunar_exp.task import observations as O
from studies.common import add_output_options

VARIANTS = {
    "as configured": [],
    "physics step 1 ms": ["env.physics_timestep=0.001"],
    "physics step 0.5 ms": ["env.physics_timestep=0.0005"],
    "ankle 10x stiffer and damped": ["robot.leg.ankle.stiffness=200", "robot.leg.ankle.damping=20"],
    "soil damping ratio 1.0": ["env.soil.damping_ratio=1.0"],
    "peaks over the control-step mean": ["task.impact_window=control_step"],
}
STROKE_LAW = dict(c_stop=0.2, a_max=3.0, k_c=10.0, k_v=2.0, m_hat=280.0, k_att=3.0, d_att=1.0,
                  eta=1.0, retraction=0.3)      # retraction_start: the controller's (conf)


class StrokeScheduledPolicy(TensorDictModule):
    """observation -> action of the stroke-scheduled force law (module docstring)."""

    def __init__(self, cfg, gains: dict):
        self.g = gains
        legs = build_model(cfg).legs               # the controller's kinematics (task/control)
        jac, hips = legs.jacobian, legs.hips
        self.J = torch.tensor(jac, dtype=torch.float32)                   # (4, 2)
        self.ext = -self.J / (self.J ** 2).sum(-1, keepdim=True)          # joints per m
        self.hips = torch.tensor(hips, dtype=torch.float32)
        self.hip = torch.tensor([N.JOINTS.index(f"{leg}_hip_pitch") for leg in N.LEGS])
        self.knee = torch.tensor([N.JOINTS.index(f"{leg}_knee_pitch") for leg in N.LEGS])
        self.kp, self.kd = float(cfg.robot.pd.kp), float(cfg.robot.pd.kd)
        self.gravity = float(cfg.env.gravity)
        self.retraction_start = float(cfg.controller.retraction_start)
        self.authority = math.radians(float(cfg.task.action.scale_deg))
        super().__init__(self.act, in_keys=[OBS_KEY], out_keys=["action"])

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        g, o = self.g, O.split(obs)
        c, v = o["clearance"][..., 0], -o["velocity_nt"][..., 0]         # v > 0 descending
        a_star = torch.where(v > 0, v * v / (2 * (c - g["c_stop"]).clamp(min=0.02)),
                             torch.zeros_like(v)).clamp(max=g["a_max"])
        a_cmd = a_star + g["k_c"] * (g["c_stop"] - c) + g["k_v"] * v
        # each corner's height error y phi - x theta and its rate, as task/control's law
        x, y = self.hips[:, 0], self.hips[:, 1]
        corner = y * o["roll_pitch"][..., 0:1] - x * o["roll_pitch"][..., 1:2]   # (..., 4) m
        corner_rate = y * o["ang_vel"][..., 0:1] - x * o["ang_vel"][..., 1:2]    # m/s
        contact = o["foot_contact"]
        force = g["m_hat"] * ((self.gravity + a_cmd)[..., None] / 4
                              - g["k_att"] * corner - g["d_att"] * corner_rate)
        force = (force * contact).clamp(min=0.0)                        # (..., 4) N, push only
        q_hip, q_knee = -self.J[:, 0] * force, -self.J[:, 1] * force    # generalized forces
        tau_knee, tau_hip = q_knee, q_hip - q_knee                      # motor torques
        dev, qd = o["joint_pos"], o["joint_vel"]
        keep = 1.0 - g["eta"]                                           # share of Kd cancelled
        d_hip = dev[..., self.hip] + (tau_hip + keep * self.kd * qd[..., self.hip]) / self.kp
        d_knee = dev[..., self.knee] + (tau_knee - tau_hip + keep * self.kd * qd[..., self.knee]) / self.kp
        retract = g["retraction"] * (self.retraction_start - c[..., None]).clamp(min=0.0)
        on = contact > 0
        d_hip = torch.where(on, d_hip, -retract * self.ext[:, 0])
        d_knee = torch.where(on, d_knee, -retract * self.ext[:, 1])
        action = torch.zeros(*obs.shape[:-1], N.N_JOINTS, dtype=obs.dtype)
        action[..., self.hip] = d_hip / self.authority
        action[..., self.knee] = d_knee / self.authority
        return action.clamp(-1.0, 1.0)


def score(overrides: list[str], which: str, episodes: int) -> dict:
    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.evaluate import load_policy, policy_config
    from lunar_exp.rl.policies import evaluate_policy
    from lunar_exp.validate import validate

    cfg = policy_config(compose(["scenario=random", "policy=impedance", *overrides],
                                config_name="evaluate"), "impedance")
    validate(cfg)
    policy = (StrokeScheduledPolicy(cfg, STROKE_LAW) if which == "stroke-scheduled"
              else load_policy(cfg, which)[0])
    env = make_env(cfg, episodes, seed=cfg.seed, randomization=scenario_randomization(cfg),
                   purpose="eval", first_stream=0)
    t0 = time.perf_counter()
    eps = evaluate_policy(env, policy, episodes, int(cfg.env.episode_steps))
    env.close()
    lin = np.array([e["peak_lin_acc"] for e in eps])
    ang = np.array([e["peak_ang_acc"] for e in eps])
    lim = cfg.task.limits
    return {"success": float(np.mean([e["success"] for e in eps])),
            "lin_median": float(np.median(lin)), "lin_p95": float(np.quantile(lin, 0.95)),
            "lin_share_le_limit": float(np.mean(lin <= lim.lin_acc.limit)),
            "ang_median": float(np.median(ang)),
            "ang_share_le_limit": float(np.mean(ang <= lim.ang_acc.limit)),
            "seconds": time.perf_counter() - t0}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--variants", default=",".join(VARIANTS),
                   help="of the VARIANTS, comma-separated (default: all)")
    add_output_options(p)
    args = p.parse_args(argv)
    variants = args.variants.split(",")
    if set(variants) - set(VARIANTS):
        p.error(f"--variants: of {', '.join(VARIANTS)}")
    torch.set_num_threads(1)
    rows = []
    runs = [(v, w) for v in variants for w in ("nominal", "impedance")]
    runs += [(v, "stroke-scheduled") for v in ("as configured", "peaks over the control-step mean")
             if v in variants]
    for variant, which in runs:
        r = {"variant": variant, "overrides": VARIANTS[variant], "policy": which,
             **score(VARIANTS[variant], which, args.episodes)}
        rows.append(r)
        print(json.dumps(r), flush=True)
    result = {"episodes": args.episodes, "scenario": "random", "eval_seed": 0,
              "stroke_law": STROKE_LAW, "rows": rows}
    write_result("peak_sources", result, markdown(result), out=args.out)


def markdown(result: dict) -> str:
    lines = [f"# Where the peaks come from ({result['episodes']} envelope evaluation episodes, "
             f"eval seed {result['eval_seed']})", "",
             "Episode-peak linear acceleration (m/s^2, braking measure) and angular (rad/s^2): "
             "median, p95, share within the limits (2.0 / 12.0).", "",
             "| variant | policy | success | linear median | p95 | <= 2.0 | angular median | "
             "<= 12 |", "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        lines.append(f"| {r['variant']} | {r['policy']} | {r['success']:.2f} | "
                     f"{r['lin_median']:.2f} | {r['lin_p95']:.2f} | {r['lin_share_le_limit']:.2f} | "
                     f"{r['ang_median']:.1f} | {r['ang_share_le_limit']:.2f} |")
    lines += ["", "Stroke-scheduled law's settings (untuned): " +
              ", ".join(f"{k} {v:g}" for k, v in result["stroke_law"].items()) + "."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
