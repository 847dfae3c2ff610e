"""Whether the schedule oracle's touchdown leg lengths need foresight.

studies/late_oracle.py --family schedule showed that most of what the schedule oracle buys
(0.69 of the tuned peak) is gone once it takes over only at the first contact (0.93): what
matters is each leg's length as it touches down, the schedule's first knot, which the oracle
chose knowing the episode. Part of what decides it is observable before contact (the slope
under the body, the speeds, the attitude). Here, on the same 64 envelope evaluation episodes,
the tuned law with each leg lengthened by the oracle's first knot (fading to zero over the
20 ms to the second knot, the schedule's own interpolation) measures what the touchdown
lengths alone buy with foresight; then a ridge regression, shared by the four legs, maps the
first observation's features to those knots:

    u_leg(o_0) = clip(u_bar + W z(o_0, leg), 0, 1),   z: scheduled_gains.FEATURES and the
    leg's height term h_leg = hip_xy . (R^T n_s)_xy (how far above the slope the leg's hip is
    for a tilted body or slope), standardized over the 64 x 4 samples

and lands the 192 envelope evaluation episodes 64..255 that the fit never saw, beside the
intercept alone (one length for every leg and episode). Read per episode against the tuned
law on the same episode (median ratio, 95 % bootstrap interval).

Usage: python -m studies.touchdown_lengths [--ridge 1.0] [--episodes 256] [--fit-episodes N]
       [--source PATH] [--out DIR]
Reads studies/results/oracle_schedule.json (--source; --fit-episodes N: its first N
episodes); writes OUT/touchdown_lengths.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.common import tune_episodes, write_result
from lunar_exp.sim import names as N
from lunar_exp.task import observations as O
from lunar_exp.task.metrics import MARGIN, peak_summary
from studies.common import RESULTS, add_output_options
from studies.oracle import KNOTS, OFFSET_RANGE, Schedule, controller_cfg, median_interval
from studies.scheduled_gains import FEATURES, features, first_observations, relative


def leg_heights(obs: np.ndarray, hips: np.ndarray) -> np.ndarray:
    """First observations (B, D) -> (B, 4): each hip's x, y (body frame) against the support
    direction seen from the body: positive where that hip is higher above the support plane."""
    n = O.split(obs)["support_dir"]
    return (hips[None] * n[:, None, :2]).sum(-1)


def land(cfg, first_knot_u: np.ndarray) -> list[dict]:
    """Episodes 0..B-1 (evaluation stream) of the tuned law with env b's legs lengthened by the
    first knot u (B, 4) in the schedule's unit cube (0.5: none), the later knots at zero."""
    B = len(first_knot_u)
    u = np.full((B, 4, len(KNOTS)), 0.5)
    u[:, :, 0] = first_knot_u
    schedule = Schedule(cfg)
    schedule.set(u.reshape(B, -1))
    return tune_episodes(cfg, schedule.policy, B, 0, purpose="eval")


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--ridge", type=float, default=1.0)
    p.add_argument("--episodes", type=int, default=256)
    p.add_argument("--fit-episodes", type=int,
                   help="fit on the oracle's first N episodes (default: all of them)")
    p.add_argument("--source", type=Path, default=RESULTS / "oracle_schedule.json",
                   help="the schedule oracle's result (default: %(default)s)")
    add_output_options(p)
    args = p.parse_args(argv)
    oracle = json.loads(args.source.read_text())
    fitted = oracle["episodes"][:args.fit_episodes]
    n_fit, n = len(fitted), args.episodes
    if n <= n_fit:
        raise SystemExit(f"--episodes {n}: must exceed the oracle's {n_fit}")
    cfg = controller_cfg()
    from lunar_exp.rl.impedance import ImpedancePolicy

    hips = ImpedancePolicy(cfg, cfg.controller).hips.numpy().astype(float)
    obs = first_observations(cfg, n)
    glob = features(obs, float(cfg.env.gravity))                         # (n, 4)
    h = leg_heights(obs, hips)                                            # (n, 4 legs)
    x = np.concatenate([np.repeat(glob[:, None], 4, 1), h[..., None]], -1)   # (n, 4, 5)
    knots = np.array([Schedule.point(e) for e in fitted]).reshape(n_fit, 4, len(KNOTS))[:, :, 0]
    xs = x[:n_fit].reshape(-1, x.shape[-1])
    mu, sd = xs.mean(0), xs.std(0)
    z = (x - mu) / sd
    zf, uf = z[:n_fit].reshape(-1, z.shape[-1]), knots.reshape(-1)
    u_bar = uf.mean()
    w = np.linalg.solve(zf.T @ zf + args.ridge * np.eye(zf.shape[1]), zf.T @ (uf - u_bar))
    fit = np.clip(u_bar + z @ w, 0.0, 1.0)                                # (n, 4)
    resid = uf - (u_bar + zf @ w)
    r2 = 1.0 - resid.var() / uf.var()

    oracle_u = np.full((n, 4), 0.5)
    oracle_u[:n_fit] = knots                                              # known on 0..63 only
    laws = {"tuned": np.full((n, 4), 0.5), "oracle's touchdown lengths": oracle_u,
            "one length (intercept)": np.full((n, 4), u_bar), "fitted on o_0": fit}
    eps = {k: land(cfg, u) for k, u in laws.items()}
    peak = {k: np.array([e["peak_lin_acc"] for e in v]) for k, v in eps.items()}
    lim = cfg.task.limits
    rows = {}
    for name in laws:
        for part, sl in ((f"episodes 0-{n_fit - 1} (the oracle's)", slice(0, n_fit)),
                         (f"episodes {n_fit}-{n - 1} (held out)", slice(n_fit, n))):
            if name == "oracle's touchdown lengths" and sl.start:
                continue                                  # the oracle knows only its episodes
            ratio = peak[name][sl] / peak["tuned"][sl]
            rows[f"{name}, {part}"] = {**peak_summary(eps[name][sl], lim),
                                       "over_tuned": float(np.median(ratio)),
                                       "over_tuned_ci95": median_interval(ratio),
                                       "share_at_least_25pct_below":
                                           float(np.mean(ratio <= 1 - MARGIN))}
    mm = 1e3 * 2 * OFFSET_RANGE            # unit-cube step -> mm of leg length
    names = [*FEATURES, "leg_height"]
    result = {"setup": {"oracle": relative(args.source),
                        "fitted_samples": int(zf.shape[0]), "held_out_episodes": [n_fit, n],
                        "ridge": args.ridge, "features": names, "feature_mean": mu.tolist(),
                        "feature_std": sd.tolist(), "legs": list(N.LEGS)},
              "intercept_mm": float((u_bar - 0.5) * mm),
              "slopes_mm_per_std": dict(zip(names, np.round(w * mm, 3).tolist())),
              "in_sample_r2": float(r2), "laws": rows}
    md = ["# The schedule oracle's touchdown leg lengths, with and without foresight", "",
          f"`python -m studies.touchdown_lengths --ridge {args.ridge} --episodes {n}`: the tuned "
          "law with each leg lengthened up to its touchdown by the oracle's first knot (fading "
          "to zero by the second, 20 ms after contact), and by a ridge fit of that knot on the "
          f"first observation ({', '.join(names)}; shared by the legs, in-sample R^2 "
          f"{r2:.2f}); per episode against the tuned law on the same episode.", "",
          "| law | success | median peak lin | <= 2.0 | per episode / tuned (95 % interval) | "
          "episodes >= 25 % below |", "|---|---|---|---|---|---|"]
    for name, r in rows.items():
        lo, hi = r["over_tuned_ci95"]
        md.append(f"| {name} | {r['success']:.2f} | {r['median_peak_lin']:.2f} | "
                  f"{r['lin_within']:.2f} | {r['over_tuned']:.3f} ({lo:.3f}-{hi:.3f}) | "
                  f"{r['share_at_least_25pct_below']:.2f} |")
    md += ["", f"Intercept: {result['intercept_mm']:+.1f} mm; slopes (mm per standard deviation): "
           + ", ".join(f"{k} {v:+.1f}" for k, v in result["slopes_mm_per_std"].items())]
    write_result("touchdown_lengths", result, md, out=args.out, config=cfg)


if __name__ == "__main__":
    main()
