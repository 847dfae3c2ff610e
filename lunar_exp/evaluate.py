"""python -m lunar_exp.evaluate checkpoint=PATH | policy=nominal|impedance  scenario=tc1|tc2|tc3|random
                              [video=true [compare=nominal|impedance|PATH]]

Scores a policy on a scenario with a deterministic policy; writes eval.json (summary and every
episode), eval.md (the paper's 7.2 metrics and the accelerations of episode 0 over time) and,
with video=true, MP4s of the first video.episodes episodes into the run dir."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from lunar_exp import jsonio
from lunar_exp.config import CONF_DIR
from lunar_exp.rundir import WriteError, new_path, write_new
from lunar_exp.validate import (EVAL_BATCH, MAX_EVAL_EPISODES, ConfigError, check_checkpoint,
                                 check_memory, validate)

BASELINES = ("nominal", "impedance")     # policies that need no checkpoint


def policy_config(cfg, which: str | None = None):
    """The config `which` (default: the config's policy) runs under: the baselines are defined
    as residuals about the nominal posture, so they run with task.action.base=nominal and
    residual actions whatever the config says (a checkpoint runs on the action mapping it was
    trained with: rl.checkpoint refuses another)."""
    from omegaconf import open_dict

    which = which or cfg.policy
    act = cfg.task.action
    if which not in BASELINES or (act.base == "nominal" and act.residual):
        return cfg
    cfg = cfg.copy()
    with open_dict(cfg):
        cfg.task.action.base = "nominal"
        cfg.task.action.residual = True
        cfg.task.action.space = "joints"
    return cfg


def load_policy(cfg, which: str | None = None):
    """-> (policy module, description) of `which` ("nominal", "impedance" or a checkpoint
    path; default: the config's policy)."""
    from lunar_exp.rl.policies import NominalPolicy, checkpoint_policy

    which = which or (cfg.policy if cfg.policy in BASELINES else cfg.checkpoint)
    if which == "nominal":
        return NominalPolicy(), "nominal (zero residual)"
    if which == "impedance":
        from lunar_exp.rl.impedance import ImpedancePolicy

        return ImpedancePolicy(cfg, cfg.controller), "impedance (classical)"
    _, policy, desc = checkpoint_policy(which, cfg)
    return policy, desc


def media(cfg, policy, desc: str, rand, out_dir: Path, first_episode: dict) -> str:
    """Episode 0's accelerations over time (PNG), and with video.enabled the videos of the
    first video.episodes episodes (MP4, `compare` beside); -> their Markdown for eval.md.
    Both re-run their episodes on the reference stepper at physics-substep resolution."""
    from lunar_exp.analysis.phases import plot_accelerations
    from lunar_exp.analysis.record import record_episode
    from lunar_exp.video.clip import limits_of

    def record(pol, i, which=None):
        return record_episode(policy_config(cfg, which), pol, rand, seed=cfg.seed, purpose="eval",
                              stream=i)

    limits = limits_of(cfg)
    rec0 = record(policy, 0)
    png = new_path(out_dir / "accelerations.png")
    peak = float(max(rec0.info["peak_lin_acc"]))
    plot_accelerations(rec0, png, limits, f"{cfg.scenario.name}, episode 0: {desc}")
    md = [f"\n## Episode 0 over time\n\n![accelerations of episode 0]({png.name})\n\n"
          f"Re-run on the reference stepper: episode-peak linear acceleration {peak:.2f} m/s^2 "
          f"(eval.json's episode 0: {first_episode['peak_lin_acc']:.2f}).\n"]
    if not cfg.video.enabled:
        return "".join(md)
    from lunar_exp.video import gl
    from lunar_exp.video.clip import ClipSettings, write_clip

    backend = gl.select_backend()
    other = load_policy(cfg, cfg.compare) if cfg.compare else None
    settings = ClipSettings.from_config(cfg.video)
    md.append("\n## Videos\n\n")
    for i in range(cfg.video.episodes):
        recs, titles = [rec0 if i == 0 else record(policy, i)], [desc]
        if other is not None:
            recs.append(record(other[0], i, cfg.compare))
            titles.append(other[1])
        name = f"video_ep{i:03d}" + ("_compare" if other is not None else "") + ".mp4"
        info = write_clip(recs, titles, new_path(out_dir / name), settings, cfg.video, limits,
                          backend)
        print(f"video: {info['path']} ({info['frames']} frames, {info['render_fps']:.1f} "
              "frames/s rendered)")
        md.append(f"* [episode {i}]({Path(info['path']).name})" +
                  (f": left {titles[0]}, right {titles[1]}" if other is not None else "") + "\n")
    return "".join(md)


def evaluate(cfg, out_dir: Path) -> dict:
    import torch

    from lunar_exp.envs.factory import episodes_hash, make_env, scenario_randomization
    from lunar_exp.rl.policies import evaluate_policy
    from lunar_exp.task.metrics import summarize

    torch.set_num_threads(cfg.threads)
    own = policy_config(cfg)      # media() picks each policy's own (a compare may differ)
    policy, desc = load_policy(own)
    rand = scenario_randomization(cfg)
    episodes, rounds = [], math.ceil(cfg.episodes / EVAL_BATCH)
    for r in range(rounds):
        n = min(EVAL_BATCH, cfg.episodes - r * EVAL_BATCH)
        # Episode i of an evaluation is stream i of (seed, "eval"), whatever the round size.
        env = make_env(own, n, seed=cfg.seed, randomization=rand, purpose="eval",
                       first_stream=r * EVAL_BATCH)
        episodes += evaluate_policy(env, policy, n, int(cfg.env.episode_steps))
        env.close()
    summary = summarize(episodes)
    result = {"policy": desc, "scenario": cfg.scenario.name,
              "scenario_description": cfg.scenario.description, "seed": cfg.seed,
              "episodes_hash": episodes_hash(own, rand, cfg.seed, cfg.episodes),
              "summary": summary, "episodes": episodes}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    extra = media(cfg, policy, desc, rand, out_dir, episodes[0]) if cfg.media else ""
    write_new(out_dir / "eval.json", jsonio.dumps(result, indent=2))
    write_new(out_dir / "eval.md", markdown(result) + extra)
    if cfg.export and cfg.policy == "checkpoint":
        from lunar_exp.rl.export import export_actor

        from omegaconf import OmegaConf

        from lunar_exp.rl.checkpoint import meaning_overrides

        from lunar_exp.task.observations import layout_of

        export_actor(policy, new_path(out_dir / "actor.pt"),
                     meaning_overrides(OmegaConf.to_container(cfg, resolve=True)),
                     layout_of(cfg.task.observation))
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


def check_policy(cfg) -> None:
    """policy and checkpoint (evaluate's and the viewer's)."""
    if cfg.policy not in ("checkpoint", *BASELINES):
        raise ConfigError(f"policy={cfg.policy!r}: allowed {['checkpoint', *BASELINES]}")
    if cfg.policy == "checkpoint":
        if not isinstance(cfg.checkpoint, str) or not cfg.checkpoint:
            raise ConfigError("checkpoint: required with policy=checkpoint (or policy=nominal "
                              "or policy=impedance)")
        check_checkpoint(cfg.checkpoint, cfg, "checkpoint")
    elif isinstance(cfg.checkpoint, str) and cfg.checkpoint:   # (a preset's is a mapping)
        raise ConfigError(f"checkpoint={cfg.checkpoint}: policy={cfg.policy} runs no checkpoint; "
                          "use policy=checkpoint (the default) or drop checkpoint=")


def check(cfg) -> None:
    """The evaluate-only keys (validate() checks the rest)."""
    check_policy(cfg)
    if isinstance(cfg.episodes, bool) or not isinstance(cfg.episodes, int) or \
            not 1 <= cfg.episodes <= MAX_EVAL_EPISODES:
        raise ConfigError(f"episodes={cfg.episodes}: must be an integer in [1, {MAX_EVAL_EPISODES}]")
    batch = min(cfg.episodes, EVAL_BATCH)        # what one round steps at once
    check_memory(cfg, batch, episodes=batch, envs_key="episodes")
    if cfg.export is True and cfg.policy != "checkpoint":
        raise ConfigError(f"export=true: exports a checkpoint's actor; policy={cfg.policy} has none")
    if not isinstance(cfg.media, bool):
        raise ConfigError(f"media={cfg.media}: must be true or false")
    if cfg.video.enabled and not cfg.media:
        raise ConfigError("media=false: no videos either; video=true needs media=true")
    if cfg.compare is not None:
        if not cfg.video.enabled:
            raise ConfigError(f"compare={cfg.compare}: shown beside the policy in the videos; "
                              "needs video=true")
        if cfg.compare not in BASELINES:
            check_checkpoint(cfg.compare, cfg, "compare")
    if cfg.video.enabled:
        if cfg.video.episodes > cfg.episodes:
            raise ConfigError(f"video.episodes={cfg.video.episodes}: more than the "
                              f"episodes={cfg.episodes} evaluated")
        from lunar_exp.video import gl

        try:
            gl.select_backend()
        except gl.NoGLBackend as e:
            raise ConfigError(f"video=true: {e}") from None


def main() -> None:
    """The console entry point (lunar-evaluate, python -m lunar_exp.evaluate)."""
    from lunar_exp.cli import expand_video_flag, ignore_file_size_signal, precheck
    from lunar_exp.rl.checkpoint import with_meaning

    sys.argv[1:] = expand_video_flag(sys.argv[1:])
    given = [a for a in sys.argv[1:] if "=" in a and not a.startswith("-")]
    sys.argv[1:] += with_meaning(given)[len(given):]     # the checkpoint's own action mapping
    precheck("evaluate", extra=check)
    ignore_file_size_signal()
    _hydra_main()


@hydra.main(config_path=str(CONF_DIR), config_name="evaluate", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        validate(cfg, "evaluate")
        check(cfg)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)
    try:
        evaluate(cfg, Path(HydraConfig.get().runtime.output_dir))
    except WriteError as e:
        print(f"evaluation stopped: cannot write {e}; what was written before is intact",
              file=sys.stderr)
        sys.exit(3)


if __name__ == "__main__":
    main()
