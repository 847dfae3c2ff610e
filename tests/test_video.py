"""Videos, the acceleration figure and the viewer's refusals, headless.

CI exports MUJOCO_GL=disable; the rendering test runs its own process with MUJOCO_GL=egl
(Mesa renders on the CPU), as a user on a headless machine would."""
import json
import os
import re
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

from lunar_exp.config import compose
from lunar_exp.validate import ConfigError, validate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
W, H, STRIP = 96, 64, 48
SHORT = ["+experiment=smoke", "scenario=tc3", "env.episode_steps=5", "task.success.window=0.1",
         f"video.width={W}", f"video.height={H}", f"video.strip_height={STRIP}"]

# Evaluate from the command line with a side-by-side video, then one training-evaluation video;
# prints what the files hold, read back with imageio.
RENDER = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    import imageio.v2 as imageio
    import numpy as np

    out, short = Path(sys.argv[1]), sys.argv[2:]
    sys.argv = ["lunar_exp.evaluate", "policy=nominal", "episodes=1", "video=true",
                "compare=nominal", f"hydra.run.dir={out / 'eval'}", *short]
    from lunar_exp.evaluate import main
    main()

    from lunar_exp.config import compose
    from lunar_exp.envs.factory import scenario_randomization
    from lunar_exp.rl.policies import NominalPolicy
    from lunar_exp.video.training import EvalVideos
    cfg = compose(short + ["eval.video_every=2"])
    videos = EvalVideos(cfg, out / "train", scenario_randomization(cfg))
    made = [videos.after_evaluation(NominalPolicy(), it, 100 * it, last=False) for it in (1, 2)]

    def describe(path):
        frames = np.stack(imageio.mimread(path, memtest=False))
        pic = frames[:, :__H__].astype(float)
        return {"shape": list(frames.shape), "picture_std": float(pic.std(axis=(1, 2, 3)).min()),
                "distinct": int(len(np.unique(frames[0].reshape(-1, 3), axis=0)))}

    print(json.dumps({"eval": describe(next((out / "eval").glob("video_ep000*.mp4"))),
                      "train_made": [str(m) if m else None for m in made],
                      "train": describe(made[1]),
                      "eval_md": (out / "eval" / "eval.md").read_text()}))
""").replace("__H__", str(H))


def _env(**changes):
    env = {k: v for k, v in os.environ.items() if k not in changes or changes[k] is not None}
    env.update({k: v for k, v in changes.items() if v is not None})
    return env


def _egl_missing() -> str | None:
    """Why EGL cannot render here (None: it can); the probe runs in its own process."""
    from lunar_exp.video import gl

    return gl.probe("egl", _env(MUJOCO_GL="egl"))


@pytest.mark.slow
def test_renders_a_short_episode_to_mp4_and_reads_it_back(tmp_path):
    why = _egl_missing()
    if why:
        pytest.skip(f"EGL does not render on this machine: {why}")
    p = subprocess.run([sys.executable, "-c", RENDER, str(tmp_path), *SHORT], cwd=ROOT,
                       env=_env(MUJOCO_GL="egl"), capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    # 5 control steps at 50 fps: one frame each; two policies side by side, strip under each.
    assert got["eval"]["shape"] == [5, H + STRIP, 2 * W, 3]
    assert got["train"]["shape"] == [5, H + STRIP, W, 3]
    for clip in ("eval", "train"):
        assert got[clip]["picture_std"] > 5, got[clip]          # a picture, not a flat colour
        assert got[clip]["distinct"] > 50, got[clip]
    assert got["train_made"][0] is None and got["train_made"][1].endswith("eval_iter_000002.mp4")
    assert "(video_ep000_compare.mp4)" in got["eval_md"]
    assert "![accelerations of episode 0](accelerations.png)" in got["eval_md"]
    assert (tmp_path / "eval" / "accelerations.png").stat().st_size > 10_000
    # The re-run episode (figure, videos) is the one the batched evaluation scored.
    rerun, scored = re.search(r"acceleration (\S+) m/s\^2 \(eval.json's episode 0: (\S+)\)",
                              got["eval_md"]).groups()
    assert rerun == scored


def test_frame_schedule_real_time_and_slow_motion(monkeypatch):
    from lunar_exp.video import clip

    rec = SimpleNamespace(qpos=np.zeros((50, 1)), dt=0.002)      # 5 control steps of 10
    base = clip.ClipSettings(W, H, STRIP, fps=50, slow_motion=False, slow_window=(0.01, 0.02))
    idx, slow = clip.schedule([rec], base)
    assert idx.tolist() == [9, 19, 29, 39, 49] and not slow.any()
    assert clip.schedule([rec], clip.ClipSettings(W, H, STRIP, 25, False, (0, 0)))[0].tolist() == [19, 39]
    # Touchdown at 0.05 s: every substep of [0.04, 0.07) s, real time elsewhere.
    monkeypatch.setattr(clip, "first_touchdown", lambda r: 0.05)
    idx, slow = clip.schedule([rec], clip.ClipSettings(W, H, STRIP, 50, True, (0.01, 0.02)))
    assert idx.tolist() == [9, *range(19, 34), 39, 49]
    assert slow.tolist() == [False] + [True] * 15 + [False, False]
    # The longer of two recordings sets the length; seconds cuts it.
    longer = SimpleNamespace(qpos=np.zeros((70, 1)), dt=0.002)
    assert clip.schedule([rec, longer], base)[0][-1] == 69
    assert clip.schedule([rec], clip.ClipSettings(W, H, STRIP, 50, False, (0, 0), seconds=0.04))[0].tolist() == [9, 19]


def _cli(monkeypatch, capsys, module, argv):
    monkeypatch.setattr(sys, "argv", [module, *argv])
    mod = __import__(module, fromlist=["main"])
    with pytest.raises(SystemExit) as exit_:
        mod.main()
    return exit_.value.code, capsys.readouterr().err.strip()


def test_video_is_refused_in_one_line_when_no_gl_backend_works(monkeypatch, capsys, tmp_path):
    from lunar_exp.video import gl

    # No display (glfw needs one), and a PyOpenGL platform that neither EGL nor OSMesa accepts.
    for var in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("PYOPENGL_PLATFORM", "no-such-platform")
    gl.select_backend.cache_clear()
    try:
        code, err = _cli(monkeypatch, capsys, "lunar_exp.evaluate",
                         ["policy=nominal", "video=true", f"hydra.run.dir={tmp_path / 'ev'}"])
    finally:
        gl.select_backend.cache_clear()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("config error: video=true: no OpenGL backend"), err
    for tried in ("egl (", "osmesa (", "glfw (no DISPLAY or WAYLAND_DISPLAY)"):
        assert tried in err, err
    assert not (tmp_path / "ev").exists()               # refused before anything ran


def test_gl_candidates_follow_mujoco_gl():
    from lunar_exp.video import gl

    assert gl.candidates({"MUJOCO_GL": "osmesa"}) == ("osmesa",)
    assert gl.candidates({"MUJOCO_GL": "disable"}) == gl.BACKENDS
    assert gl.candidates({}) == ("egl", "osmesa", "glfw")
    assert gl.probe("glfw", {}) == "no DISPLAY or WAYLAND_DISPLAY"


def test_view_refuses_headless_before_any_simulation(monkeypatch, capsys):
    import lunar_exp.view as view

    for var in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(view, "view", lambda cfg: pytest.fail("the viewer started"))
    code, err = _cli(monkeypatch, capsys, "lunar_exp.view", ["policy=nominal", "scenario=tc3"])
    assert code == 2 and len(err.splitlines()) == 1 and "no display" in err, err


@pytest.mark.slow
def test_view_refuses_a_bad_key_with_a_display(monkeypatch, capsys):
    import lunar_exp.view as view

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(view, "view", lambda cfg: pytest.fail("the viewer started"))
    for argv, needle in ((["policy=nominal", "episode=-1"], "episode=-1"),
                         (["policy=nominal", "slowdowns=[0.5]"], "slowdowns"),
                         (["scenario=tc3"], "checkpoint: required")):
        code, err = _cli(monkeypatch, capsys, "lunar_exp.view", argv)
        assert code == 2 and len(err.splitlines()) == 1 and needle in err, (argv, err)


BAD_VIDEO = [(["video.width=641"], "video.width=641: must be even"),
             (["video.fps=1000"], "video.fps=1000"),
             (["video.strip_height=10"], "video.strip_height"),
             (["video.slow_window=[-0.1,0.2]"], "video.slow_window"),
             (["video.camera.distance=0"], "video.camera.distance"),
             (["video.grid.spacing=0.001"], "video.grid.spacing"),
             (["video.gif.fps=60"], "video.gif.fps"),
             (["eval.video_every=-1"], "eval.video_every"),
             (["+video.colour=red"], "video.colour: unknown key")]


@pytest.mark.parametrize("overrides, needle", BAD_VIDEO, ids=[o[0] for o, _ in BAD_VIDEO])
def test_bad_video_keys_are_refused_naming_the_key(overrides, needle):
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[")):
        validate(compose(overrides))


def test_evaluate_video_keys(monkeypatch):
    from lunar_exp.cli import expand_video_flag
    from lunar_exp.evaluate import check

    assert expand_video_flag(["video=true", "video=False", "video.fps=25", "x=1"]) == \
        ["video.enabled=true", "video.enabled=false", "video.fps=25", "x=1"]
    ev = lambda *o: compose(["policy=nominal", *o], config_name="evaluate")   # noqa: E731
    with pytest.raises(ConfigError, match="compare=nominal: .* needs video=true"):
        check(ev("compare=nominal"))
    with pytest.raises(ConfigError, match="media=false: no videos either"):
        check(ev("video.enabled=true", "media=false"))
    with pytest.raises(ConfigError, match="media=maybe: must be true or false"):
        check(ev("media=maybe"))
    with pytest.raises(ConfigError, match="compare=nope.pt: no such checkpoint file"):
        check(ev("video.enabled=true", "compare=nope.pt"))
    with pytest.raises(ConfigError, match="video.episodes=3: more than the episodes=2"):
        check(ev("video.enabled=true", "video.episodes=3", "episodes=2"))


def test_report_links_each_runs_videos(tmp_path):
    from lunar_exp.report import main as report

    run = tmp_path / "runs" / "r0"
    (run / "videos").mkdir(parents=True)
    (run / "metrics.jsonl").write_text(json.dumps({"frames": 512, "iteration": 1,
                                                   "eval/return": 1.0}) + "\n")
    for it in (10, 20):
        (run / "videos" / f"eval_iter_{it:06d}.mp4").write_bytes(b"")
    report([str(tmp_path / "runs"), "--out", str(tmp_path / "rep")])
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "## Evaluation videos" in md
    assert "[iter_000010](../runs/r0/videos/eval_iter_000010.mp4)" in md
    assert "[iter_000020](../runs/r0/videos/eval_iter_000020.mp4)" in md


def test_logger_records_the_video_path_relative_to_the_run(tmp_path):
    from lunar_exp.rl.logger import RunLogger

    log = RunLogger(compose(["wandb.mode=disabled"]), tmp_path)
    log.log({"iteration": 3}, step=99, videos={"eval/video": tmp_path / "videos" / "a.mp4"})
    log.close()
    row = json.loads((tmp_path / "metrics.jsonl").read_text())
    assert row == {"frames": 99, "iteration": 3, "eval/video": "videos/a.mp4"}
