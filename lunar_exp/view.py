"""python -m lunar_exp.view checkpoint=PATH | policy=nominal|impedance  [scenario=tc3] [episode=0]

MuJoCo's interactive viewer (mujoco.viewer.launch_passive) on evaluation episode `episode`
of the scenario, stepped by the policy on the reference stepper at real time. Keys of this
viewer: Space pause/run, Z slower (cycles `slowdowns`), Enter restart the episode, N the
next episode. The mouse moves the camera as in MuJoCo's viewer. Needs a display: on a
headless machine it says so in one line and exits 2; videos need none
(python -m lunar_exp.evaluate ... video=true)."""
from __future__ import annotations

import math
import sys
import threading
import time

from lunar_exp.validate import MAX_EVAL_EPISODES, ConfigError

KEY_SPACE, KEY_ENTER, KEY_N, KEY_Z = 32, 257, 78, 90        # GLFW key codes


class Controls:
    """What the keys asked for; the viewer's thread writes, the stepping loop reads."""

    def __init__(self, slowdowns):
        self.slowdowns = [float(x) for x in slowdowns]
        self.slow = 0
        self.paused = False
        self.restart = False
        self.next = False
        self._lock = threading.Lock()

    def key(self, keycode: int):
        with self._lock:
            if keycode == KEY_SPACE:
                self.paused = not self.paused
            elif keycode == KEY_Z:
                self.slow = (self.slow + 1) % len(self.slowdowns)
            elif keycode == KEY_ENTER:
                self.restart = True
            elif keycode == KEY_N:
                self.next = True

    def take_episode_request(self) -> str | None:
        with self._lock:
            req = "next" if self.next else "restart" if self.restart else None
            self.next = self.restart = False
            return req

    @property
    def slowdown(self) -> float:
        return self.slowdowns[self.slow]


def check(cfg) -> None:
    """The viewer's keys (validate() checks the rest)."""
    from lunar_exp.evaluate import check_policy

    check_policy(cfg)
    e = cfg.episode
    if isinstance(e, bool) or not isinstance(e, int) or not 0 <= e <= MAX_EVAL_EPISODES:
        raise ConfigError(f"episode={e}: must be an integer in [0, {MAX_EVAL_EPISODES}]")
    if not cfg.slowdowns or any(isinstance(x, bool) or not isinstance(x, (int, float)) or
                                not 1 <= x < math.inf for x in cfg.slowdowns):
        raise ConfigError(f"slowdowns={list(cfg.slowdowns)}: must be a non-empty list of "
                          "numbers >= 1")


def view(cfg) -> None:
    import mujoco.viewer
    import torch
    from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

    from lunar_exp.envs.factory import scenario_randomization
    from lunar_exp.envs.torchrl_env import ComposerLandingEnv
    from lunar_exp.evaluate import load_policy, policy_config

    torch.set_num_threads(cfg.threads)
    cfg = policy_config(cfg)
    policy, desc = load_policy(cfg)
    episode = int(cfg.episode)
    env = ComposerLandingEnv(cfg, randomization=scenario_randomization(cfg), seed=cfg.seed,
                             purpose="eval", first_stream=episode)
    controls = Controls(cfg.slowdowns)
    dt = float(cfg.env.control_timestep)
    print(f"view: {cfg.scenario.name} episode {episode}, {desc}; keys: Space pause, "
          "Z slower, Enter restart, N next episode")
    td = env.reset()
    physics = env.physics          # the same model and data for every episode of this env
    done = False
    with mujoco.viewer.launch_passive(physics.model.ptr, physics.data.ptr,
                                      key_callback=controls.key) as viewer, \
            torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        while viewer.is_running():
            tick = time.perf_counter()
            req = controls.take_episode_request()
            if req is not None:
                episode += req == "next"
                # Episode i of an evaluation is the first episode of stream i.
                env.first_stream = episode
                env.set_seed(cfg.seed)
                with viewer.lock():
                    td = env.reset()
                done = False
                print(f"view: episode {episode}")
            elif not controls.paused and not done:
                with viewer.lock():
                    td = env.step(policy(td))
                done = bool(td["next", "done"].item())
                td = step_mdp(td)
                if done:
                    info = env.task.result.info
                    print(f"view: episode {episode} ended at {float(physics.data.time):.2f} s "
                          f"(peak lin acc {float(info['peak_lin_acc'][0]):.2f} m/s^2); "
                          "Enter restarts, N shows the next")
            viewer.sync()
            time.sleep(max(0.0, dt * controls.slowdown - (time.perf_counter() - tick)))
    env.close()


def main(argv=None) -> None:
    """The console entry point (lunar-view, python -m lunar_exp.view)."""
    from lunar_exp.cli import precheck, refuse
    from lunar_exp.config import compose
    from lunar_exp.video.gl import has_display

    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        return
    if not has_display():
        print("view: no display (DISPLAY and WAYLAND_DISPLAY are unset): MuJoCo's viewer needs "
              "a window; headless, render a video: python -m lunar_exp.evaluate ... video=true",
              file=sys.stderr)
        sys.exit(2)
    if any(a.startswith("-") for a in argv):
        refuse(f"view: takes key=value overrides only, not {[a for a in argv if a.startswith('-')]}")
    from lunar_exp.rl.checkpoint import with_meaning

    argv = with_meaning(argv)                              # a checkpoint's own action mapping
    precheck("view", argv, extra=check, run_dir=False)     # it writes nothing
    view(compose(argv, config_name="view"))


if __name__ == "__main__":
    main()
