"""How soft can a landing be? The stroke bound on the episode peak, and where the measured
peaks come from (if a target proves physically out of reach, the bound shows it).

For each evaluation episode (eval seed stream, as lunar_exp.evaluate draws them):

* Stroke bound. Any deceleration that stops the body's normal speed v over a travel s has a
  peak of at least v^2 / (2 s). v and the clearance c are read at the last control step
  before the first foot contact (both underestimate their touchdown values, so the bound
  stays a lower bound). `strike`: s = c (the body's underside reaches the support plane);
  `window`: s = c - task.success.min_clearance (the body never dips below the clearance the
  success window asks).
* Where each policy's episode peak comes from: the impact measure per physics substep split
  into contact onsets (the first `--onset-ms` of every touchdown of any foot) and the rest
  (the legs braking, standing).
* When it comes: the time from the first foot contact to the episode peak. A policy learns of
  the contact at the end of the control step it happens in and acts from the next one, so a
  peak within a control step or two of it is out of reach of any feedback on the contact;
  what precedes it (the posture, the legs' speed) is all a policy can shape.

Run: python -m studies.impact_bound [--episodes 64] [--scenario random]
       [--checkpoint policies/residual_rollout32k.pt] [--max-steps N] [--out DIR]
Writes studies/results/impact_bound_<scenario>.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from experiments.common import policy_overrides, write_result
from lunar_exp.config import compose
from lunar_exp.sim import names as N
from studies.common import add_output_options


def episode_row(rec, min_clearance: float, onset_substeps: int, substep_s: float) -> dict:
    force = rec.stack([N.s_foot_touch(leg) for leg in N.LEGS])          # (T*S, 4)
    on = force > rec.contact_threshold
    starts = on & ~np.vstack([np.zeros((1, on.shape[1]), bool), on[:-1]])
    onset = np.zeros(len(on), bool)
    for k in np.flatnonzero(starts.any(1)):
        onset[k:k + onset_substeps] = True
    first_step = int(np.flatnonzero(rec.info["contact_count"] > 0)[0]) if on.any() else None
    lin = rec.lin_acc
    if on.any():
        first_substep = int(np.flatnonzero(on.any(1))[0])
        peak_after_ms = (int(lin.argmax()) - first_substep) * substep_s * 1000.0
    row = {"peak": float(lin.max()), "onset_peak": float(lin[onset].max(initial=0.0)),
           "rest_peak": float(lin[~onset].max(initial=0.0)),
           "success": bool(rec.info["success"].any()),
           "onsets": int(starts.sum())}
    if first_step is not None and first_step > 0:
        v = max(-float(rec.info["v_n"][first_step - 1]), 0.0)
        c = float(rec.info["clearance"][first_step - 1])
        row.update(v_td=v, c_td=c, bound_strike=v * v / (2 * c),
                   bound_window=v * v / (2 * max(c - min_clearance, 1e-6)),
                   peak_after_contact_ms=peak_after_ms)
    return row


def summary(rows: list[dict], limit: float, control_ms: float) -> dict:
    out = {}
    for key in ("peak", "onset_peak", "rest_peak", "bound_strike", "bound_window", "v_td", "c_td"):
        x = np.array([r[key] for r in rows if key in r])
        if len(x):
            out[key] = {"median": float(np.median(x)), "p95": float(np.quantile(x, 0.95)),
                        "share_le_limit": float(np.mean(x <= limit))}
    out["success"] = float(np.mean([r["success"] for r in rows]))
    out["onset_sets_peak"] = float(np.mean([r["onset_peak"] >= r["rest_peak"] for r in rows]))
    after = np.array([r["peak_after_contact_ms"] for r in rows if "peak_after_contact_ms" in r])
    if len(after):
        out["peak_after_contact_ms"] = {
            "median": float(np.median(after)), "p10": float(np.quantile(after, 0.1)),
            "p90": float(np.quantile(after, 0.9)),
            # within one / three control steps of the first contact
            **{f"share_within_{n}_steps": float(np.mean(after < n * control_ms)) for n in (1, 3)}}
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--scenario", default="random")
    p.add_argument("--checkpoint", default="policies/residual_rollout32k.pt")
    p.add_argument("--onset-ms", type=float, default=10.0)
    p.add_argument("--max-steps", type=int,
                   help="record at most N control steps of each episode (default: all)")
    add_output_options(p)
    args = p.parse_args(argv)

    from lunar_exp.analysis.record import record_episode
    from lunar_exp.envs.factory import scenario_randomization
    from lunar_exp.evaluate import load_policy, policy_config

    cfg = compose([f"scenario={args.scenario}", *policy_overrides(args.checkpoint)],
                  config_name="evaluate")
    rand = scenario_randomization(cfg)
    onset_substeps = max(1, round(args.onset_ms / 1000 / cfg.env.physics_timestep))
    limit = float(cfg.task.limits.lin_acc.limit)
    control_ms = float(cfg.env.control_timestep) * 1000.0
    result = {"scenario": args.scenario, "episodes": args.episodes, "seed": int(cfg.seed),
              "onset_ms": args.onset_ms, "limit": limit, "policies": {}}
    for which in ("nominal", "impedance", args.checkpoint):
        policy, desc = load_policy(cfg, which)
        rows = [episode_row(record_episode(policy_config(cfg, which), policy, rand, seed=cfg.seed,
                                           purpose="eval", stream=i, max_steps=args.max_steps),
                            float(cfg.task.success.min_clearance), onset_substeps,
                            float(cfg.env.physics_timestep))
                for i in range(args.episodes)]
        result["policies"][desc] = {"summary": summary(rows, limit, control_ms),
                                    "episodes": rows}
        print(desc, json.dumps(result["policies"][desc]["summary"]["peak"]), flush=True)
    write_result(f"impact_bound_{args.scenario}", result, markdown(result), out=args.out,
                 config=cfg)


def markdown(result: dict) -> str:
    lim = result["limit"]
    lines = [f"# Impact bound, {result['scenario']} ({result['episodes']} evaluation episodes, "
             f"seed {result['seed']})", "",
             f"Medians over episodes (m/s^2); in brackets the share <= the {lim} m/s^2 limit. "
             f"Onsets: the first {result['onset_ms']:g} ms of every foot touchdown.", "",
             "| policy | success | episode peak | peak at onsets | peak elsewhere | "
             "onset sets the peak | peak after the first contact (ms; share within 1 / 3 "
             "control steps) | stroke bound (strike) | stroke bound (window) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for desc, r in result["policies"].items():
        s = r["summary"]
        cell = lambda k: f"{s[k]['median']:.2f} ({s[k]['share_le_limit']:.2f})" if k in s else "-"
        t = s.get("peak_after_contact_ms")
        when = (f"{t['median']:.0f} ({t['share_within_1_steps']:.2f} / "
                f"{t['share_within_3_steps']:.2f})" if t else "-")
        lines.append(f"| {desc} | {s['success']:.2f} | {cell('peak')} | {cell('onset_peak')} | "
                     f"{cell('rest_peak')} | {s['onset_sets_peak']:.2f} | {when} | "
                     f"{cell('bound_strike')} | {cell('bound_window')} |")
    first = next(iter(result["policies"].values()))["summary"]
    lines += ["", f"Touchdown (the last control step before the first contact): normal speed "
              f"median {first['v_td']['median']:.2f} m/s (p95 {first['v_td']['p95']:.2f}), "
              f"clearance median {first['c_td']['median']:.2f} m."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
