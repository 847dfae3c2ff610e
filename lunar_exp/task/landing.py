"""The landing MDP over a batch of envs: observations (paper 6.2.1), episode peaks over physics
substeps (5.2), terminations, reward (5.3), success (5.4) and the phase label (3.1).

`LandingLogic` owns the per-env task state as arrays; a stepper (composer task or batched C
stepper) feeds it the sensordata of each control step. Nothing here touches a simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lunar_exp.config import plain
from lunar_exp.sim import names as N
from lunar_exp.sim import robot as R
from lunar_exp.task import geometry as G
from lunar_exp.task.rewards import RewardFunction, StepContext
from lunar_exp.task.signals import SensorLayout, Signals, extract

# Termination causes, in priority order when several happen in one step.
CAUSES = ("none", "physics", "body_contact", "lin_acc", "ang_acc", "tilt", "success", "time_limit")
CAUSE = {c: i for i, c in enumerate(CAUSES)}
PHASES = ("contact_preparation", "energy_dissipation", "stabilization")

# Observation names and sizes (paper 6.2.1); the policy's input size is derived from these.
OBSERVATIONS = {
    "clearance": 1,        # min body-terrain clearance along the support direction
    "support_dir": 3,      # equivalent support direction in the body frame
    "velocity_nt": 3,      # v_n, v_t (2 components in the support plane)
    "roll_pitch": 2,       # body roll and pitch relative to the support frame
    "ang_vel": 3,          # body-frame angular velocity
    "joint_pos": N.N_JOINTS,   # q - q_nominal
    "joint_vel": N.N_JOINTS,
    "foot_contact": 4,     # binary
    "foot_force": 4,       # contact-gated mean normal force over the control step, N
    "peak_acc": 2,         # episode peaks of linear and angular acceleration
}


# Per-step diagnostics every stepper reports beside the observations (name -> dtype kind).
INFO = {
    "step_lin_acc": "float", "step_ang_acc": "float", "peak_lin_acc": "float",
    "peak_ang_acc": "float", "clearance": "float", "min_clearance": "float",
    "base_height": "float", "compression": "float", "roll": "float", "pitch": "float",
    "ang_vel_norm": "float", "v_n": "float", "contact_count": "int", "phase": "int",
    "cause": "int", "success": "bool", "buffered": "bool",
}


def phase_update(phase: np.ndarray, touched: np.ndarray, v_n: np.ndarray,
                 rest_velocity: float) -> np.ndarray:
    """One step of the phase label: contact preparation until the first touchdown; energy
    dissipation until the body first stops moving into the terrain (v_n >= rest_velocity, the
    maximum compression); stabilization afterwards. Monotone: a phase never returns."""
    phase = np.where(touched & (phase == 0), 1, phase)
    return np.where((phase == 1) & (v_n >= rest_velocity), 2, phase)


def split_phases(touched: np.ndarray, v_n: np.ndarray, rest_velocity: float = 0.0) -> np.ndarray:
    """Phase labels (T,) of a recorded episode; touched[t]: some foot has touched down by
    step t, v_n[t]: normal velocity."""
    phase, out = np.zeros(1, dtype=np.int64), []
    for t in range(len(v_n)):
        phase = phase_update(phase, np.array([touched[t]]), np.array([v_n[t]]), rest_velocity)
        out.append(int(phase[0]))
    return np.array(out)


@dataclass
class StepResult:
    obs: dict
    reward: np.ndarray
    terms: dict
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict


class LandingLogic:
    def __init__(self, cfg, layout: SensorLayout, batch: int):
        # Plain attribute copies of the config read in the hot path: OmegaConf attribute
        # access costs ~20 % of a batched step.
        self.task_cfg = plain(cfg.task)
        self.gravity = float(cfg.env.gravity)
        self.divergence_velocity = float(cfg.env.divergence_velocity)
        self.layout = layout
        self.B = batch
        t = cfg.task
        self.dt = cfg.env.control_timestep
        self.substeps = round(cfg.env.control_timestep / cfg.env.physics_timestep)
        self.episode_steps = int(cfg.env.episode_steps)
        self.window_steps = int(round(t.success.window / self.dt))
        self.q_nom = R.nominal_posture(cfg.robot)
        self.q_range = R.joint_ranges(cfg.robot)
        self.reward_fn = RewardFunction(cfg.reward, self.dt)
        self.body_size = tuple(cfg.robot.body.size)
        k = cfg.env.protrusions.max_count
        self.tilt = np.tile(np.eye(3), (batch, 1, 1))
        self.rocks = np.zeros((batch, k, 4))
        self._alloc()

    # ---- state -------------------------------------------------------------------------
    def _alloc(self):
        B = self.B
        self.step_count = np.zeros(B, dtype=np.int64)
        self.peak_lin = np.zeros(B)
        self.peak_ang = np.zeros(B)
        self.prev_action = np.zeros((B, N.N_JOINTS))
        self.stable_steps = np.zeros(B, dtype=np.int64)
        self.touched = np.zeros(B, dtype=bool)
        self.td_speed = np.zeros(B)       # |v_n| at first touchdown
        self.td_clearance = np.zeros(B)
        self.max_stroke = np.zeros(B)
        self.phase = np.zeros(B, dtype=np.int64)
        self.min_clearance = np.full(B, np.inf)

    def joint_targets(self, action: np.ndarray) -> np.ndarray:
        """Policy action in [-1, 1] -> joint-space PD targets, inside the joint ranges."""
        a = np.clip(action, -1.0, 1.0)
        act = self.task_cfg.action
        if act.residual:
            q = self.q_nom + math.radians(act.scale_deg) * a
        else:
            lo, hi = self.q_range[:, 0], self.q_range[:, 1]
            q = 0.5 * (lo + hi) + 0.5 * (hi - lo) * a
        return np.clip(q, self.q_range[:, 0], self.q_range[:, 1])

    def reset(self, rows: np.ndarray, sensordata: np.ndarray, tilt: np.ndarray,
              rocks: np.ndarray) -> dict:
        """Start episodes in `rows` (int indices); sensordata (len(rows), nsensordata) of the
        initial state. Returns the observations of those rows."""
        for name in ("step_count", "peak_lin", "peak_ang", "stable_steps", "td_speed",
                     "td_clearance", "max_stroke", "phase"):
            getattr(self, name)[rows] = 0
        self.prev_action[rows] = 0.0
        self.touched[rows] = False
        self.min_clearance[rows] = np.inf
        self.tilt[rows] = tilt
        self.rocks[rows] = rocks
        sig = extract(self.layout, sensordata[:, None], self.gravity)
        geo = self._geometry(sig, rows)
        self.min_clearance[rows] = geo["clearance"]
        return self._observe(sig, geo, rows)

    # ---- one control step --------------------------------------------------------------
    def _geometry(self, sig: Signals, rows) -> dict:
        rot = G.quat_to_mat(sig.quat)
        tilt = self.tilt[rows]
        pts = G.support_points(sig.foot_pos, tilt, self.rocks[rows])
        n = G.support_direction(pts, tilt)
        frame = G.support_frame(n, rot)
        clear = G.clearance(G.body_corners(sig.pos, rot, self.body_size), pts, n)
        v_n, v_t = G.decompose_velocity(sig.lin_vel, frame)
        geo = dict(rot=rot, n=n, frame=frame, clearance=clear, v_n=v_n, v_t=v_t,
                   roll_pitch=G.roll_pitch(frame, rot), tilt=G.tilt_angle(n, rot), points=pts)
        if self.task_cfg.observation.frame == "world":
            # Ablation: the same quantities in the world frame (no terrain awareness).
            z = np.tile([0.0, 0.0, 1.0], (len(v_n), 1))
            wframe = G.support_frame(z, rot)
            wv_n, wv_t = G.decompose_velocity(sig.lin_vel, wframe)
            geo["obs"] = dict(n=z, clearance=G.clearance(
                G.body_corners(sig.pos, rot, self.body_size), pts, z), v_n=wv_n, v_t=wv_t,
                roll_pitch=G.roll_pitch(wframe, rot))
        else:
            geo["obs"] = dict(n=n, clearance=clear, v_n=v_n, v_t=v_t, roll_pitch=geo["roll_pitch"])
        return geo

    def _contact(self, sig: Signals):
        thr = self.task_cfg.observation.contact_force_threshold
        return sig.foot_force[:, -1] > thr, sig.foot_force.mean(1)

    def _observe(self, sig: Signals, geo: dict, rows) -> dict:
        o = geo["obs"]
        contact, force = self._contact(sig)
        obs = {
            "clearance": o["clearance"][:, None],
            "support_dir": np.einsum("bji,bj->bi", geo["rot"], o["n"]),
            "velocity_nt": np.concatenate([o["v_n"][:, None], o["v_t"]], -1),
            "roll_pitch": o["roll_pitch"],
            "ang_vel": sig.ang_vel,
            "joint_pos": sig.joint_pos - self.q_nom,
            "joint_vel": sig.joint_vel,
            "foot_contact": contact.astype(float),
            "foot_force": force * contact,   # contact-gated: no force reading in the air
            "peak_acc": np.stack([self.peak_lin[rows], self.peak_ang[rows]], -1),
        }
        obs = {k: v.astype(np.float32) for k, v in obs.items()}
        # Every stepper's observations come from here; one check of all of them per step.
        if not np.isfinite(np.concatenate(list(obs.values()), -1)).all():
            bad = [k for k, v in obs.items() if not np.isfinite(v).all()]
            raise FloatingPointError(
                f"non-finite observation {bad[0]!r}: the physics guard should have ended this "
                "episode; check env.divergence_velocity and the contact parameters")
        return obs

    def step(self, action: np.ndarray, sensordata: np.ndarray) -> StepResult:
        """action (B, 12) in [-1, 1] as applied; sensordata (B, S, nsensordata)."""
        cfg_t = self.task_cfg
        rows = slice(None)
        sig = extract(self.layout, sensordata, self.gravity)
        geo = self._geometry(sig, rows)
        self.step_count += 1

        # Episode peaks over every physics substep: impacts last a few milliseconds.
        step_lin, step_ang = sig.lin_acc.max(1), sig.ang_acc.max(1)
        new_lin, new_ang = np.maximum(self.peak_lin, step_lin), np.maximum(self.peak_ang, step_ang)
        growth_lin, growth_ang = new_lin - self.peak_lin, new_ang - self.peak_ang
        self.peak_lin, self.peak_ang = new_lin, new_ang

        contact, force = self._contact(sig)
        thr = cfg_t.observation.contact_force_threshold
        touch_now = (sig.foot_force > thr).any(axis=(1, 2))
        first = touch_now & ~self.touched
        self.td_speed[first] = np.abs(geo["v_n"][first])
        self.td_clearance[first] = geo["clearance"][first]
        self.touched |= touch_now
        self.max_stroke = np.where(self.touched, np.maximum(
            self.max_stroke, self.td_clearance - geo["clearance"]), 0.0)
        self.min_clearance = np.minimum(self.min_clearance, geo["clearance"])
        self.phase = phase_update(self.phase, self.touched, geo["v_n"], cfg_t.phases.rest_velocity)

        # Terminations, each with its cause.
        lim = cfg_t.limits
        vmax = self.divergence_velocity
        diverged = ~sig.finite | (np.abs(sig.lin_vel).max(-1) > vmax) | \
            (np.abs(sig.ang_vel).max(-1) > vmax) | (np.abs(sig.joint_vel).max(-1) > vmax)
        checks = [("physics", diverged),
                  ("body_contact", (sig.torso_touch > 0).any(1)),
                  ("lin_acc", step_lin > lim.lin_acc.abort),
                  ("ang_acc", step_ang > lim.ang_acc.abort),
                  ("tilt", geo["tilt"] > math.radians(lim.tilt_deg))]
        cause = np.zeros(self.B, dtype=np.int64)
        for name, hit in reversed(checks):
            cause[hit] = CAUSE[name]
        failed = cause > 0

        # Success: stability window held, and the legs really buffered the landing.
        s = cfg_t.success
        rp = np.abs(geo["roll_pitch"]).max(-1)
        stable = (rp <= math.radians(s.roll_pitch_deg)) & (np.abs(geo["v_n"]) <= s.normal_velocity) \
            & (np.linalg.norm(geo["v_t"], axis=-1) <= s.tangential_velocity) \
            & (np.linalg.norm(sig.ang_vel, axis=-1) <= s.angular_velocity) \
            & (geo["clearance"] >= s.min_clearance) & (contact.mean(-1) >= s.contact_ratio)
        self.stable_steps = np.where(stable & self.touched, self.stable_steps + 1, 0)
        buffered = self.buffering_sufficient()
        succeeded = (self.stable_steps >= self.window_steps) & buffered & ~failed
        cause[succeeded] = CAUSE["success"]

        terminated = failed | (succeeded & bool(s.terminate))
        truncated = (self.step_count >= self.episode_steps) & ~terminated
        cause[truncated & ~succeeded] = CAUSE["time_limit"]
        done = terminated | truncated

        a = np.clip(action, -1.0, 1.0)
        ctx = StepContext(
            step_lin_acc=step_lin, step_ang_acc=step_ang, peak_lin_growth=growth_lin,
            peak_ang_growth=growth_ang, peak_lin_acc=self.peak_lin, peak_ang_acc=self.peak_ang,
            lin_limit=lim.lin_acc.limit, lin_abort=lim.lin_acc.abort,
            ang_limit=lim.ang_acc.limit, ang_abort=lim.ang_acc.abort,
            v_n=geo["v_n"], v_t=geo["v_t"], roll_pitch=geo["roll_pitch"], ang_vel=sig.ang_vel,
            clearance=geo["clearance"], joint_dev=sig.joint_pos - self.q_nom,
            joint_vel=sig.joint_vel, torque=sig.torque.mean(1), action=a,
            prev_action=self.prev_action, contact=contact, foot_force=force, done=done,
            failed=failed, succeeded=succeeded)
        reward, terms = self.reward_fn(ctx)
        obs = self._observe(sig, geo, rows)
        self.prev_action = a

        rpd = np.degrees(geo["roll_pitch"])
        info = {
            "step_lin_acc": step_lin, "step_ang_acc": step_ang,
            "peak_lin_acc": self.peak_lin.copy(), "peak_ang_acc": self.peak_ang.copy(),
            "clearance": geo["clearance"], "min_clearance": self.min_clearance.copy(),
            "base_height": sig.pos[:, 2] - geo["points"][:, :, 2].mean(1),
            "compression": self.max_stroke.copy(), "roll": rpd[:, 0], "pitch": rpd[:, 1],
            "ang_vel_norm": np.linalg.norm(sig.ang_vel, axis=-1), "v_n": geo["v_n"],
            "contact_count": contact.sum(-1), "phase": self.phase.copy(),
            "cause": cause, "success": succeeded, "buffered": buffered,
        }
        return StepResult(obs, reward, terms, terminated, truncated, info)

    def buffering_sufficient(self) -> np.ndarray:
        """The legs compressed at least `stroke_fraction` of the stroke needed to stop the
        touchdown speed at the linear-acceleration limit, v_td^2 / (2 a_limit)."""
        b = self.task_cfg.buffering
        need = b.stroke_fraction * self.td_speed ** 2 / (2 * self.task_cfg.limits.lin_acc.limit)
        return self.touched & (self.max_stroke >= np.maximum(need, b.min_stroke))
