"""The README's media, in one command: evaluation episode 0 of a scenario with the nominal
posture (left) beside a checkpoint (right), as a small GIF (conf/video `gif`: real time, the
first seconds) and an MP4 of the whole episode (conf/video, slow motion around the first
touchdown). Headless: needs an OpenGL backend (MUJOCO_GL=egl works on a CPU through Mesa).

Run: python -m experiments.make_media --checkpoint PATH [--scenario tc3] [--out docs/media]
Writes OUT/<scenario>_nominal_vs_learned.gif and .mp4 (replacing earlier ones: the README
links these names)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments.common import ROOT, policy_overrides

from lunar_exp.config import compose
from lunar_exp.validate import ConfigError, validate


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", required=True, help="the learned policy (right)")
    p.add_argument("--scenario", default="tc3")
    p.add_argument("--episode", type=int, default=0, help="evaluation episode index")
    p.add_argument("--out", default=str(ROOT / "docs" / "media"))
    args = p.parse_args(argv)
    from lunar_exp.evaluate import check_policy
    from lunar_exp.video import gl

    try:
        cfg = compose([f"scenario={args.scenario}", *policy_overrides(args.checkpoint),
                       "video.slow_motion=true"], config_name="evaluate")
        validate(cfg, "evaluate")
        check_policy(cfg)
        if args.episode < 0:
            raise ConfigError(f"--episode {args.episode}: must be >= 0")
        backend = gl.select_backend()
    except (ConfigError, gl.NoGLBackend) as e:
        print(f"make_media: {e}", file=sys.stderr)
        sys.exit(2)
    except Exception as e:  # noqa: BLE001 - an unknown scenario: Hydra's composition error
        print(f"make_media: {str(e).splitlines()[0]}", file=sys.stderr)
        sys.exit(2)

    from lunar_exp.analysis.record import record_episode
    from lunar_exp.envs.factory import scenario_randomization
    from lunar_exp.evaluate import load_policy, policy_config
    from lunar_exp.video.clip import ClipSettings, limits_of, write_clip

    rand = scenario_randomization(cfg)
    recs, titles = [], []
    for which in ("nominal", args.checkpoint):
        policy, desc = load_policy(cfg, which)
        recs.append(record_episode(policy_config(cfg, which), policy, rand, seed=cfg.seed,
                                   purpose="eval", stream=args.episode))
        titles.append(desc)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mp4 = ClipSettings.from_config(cfg.video)
    stem = f"{args.scenario}_nominal_vs_learned"
    for path, settings in ((out / f"{stem}.gif", mp4.gif(cfg.video.gif)), (out / f"{stem}.mp4", mp4)):
        info = write_clip(recs, titles, path, settings, cfg.video, limits_of(cfg), backend)
        print(f"{path}: {info['frames']} frames, {path.stat().st_size / 1e6:.1f} MB, "
              f"rendered at {info['render_fps']:.1f} frames/s")


if __name__ == "__main__":
    main()
