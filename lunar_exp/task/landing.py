"""The landing MDP over a batch of envs: episode peaks over physics substeps (paper 5.2),
touchdown and phases (3.1), terminations, success (5.4), reward (5.3) and observations
(6.2.1), each from its own module; this one owns the per-env task state as arrays and calls
them in order. A stepper (composer task or batched C stepper) feeds it the sensordata of each
control step. Nothing here touches a simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lunar_exp.config import plain, substeps
from lunar_exp.sim import names as N
from lunar_exp.sim import robot_params as R
from lunar_exp.sim.sensors import SensorLayout
from lunar_exp.task import geometry as G
from lunar_exp.task import observations as O
from lunar_exp.task import success as S
from lunar_exp.task.action import action_map, action_size, as_actions
from lunar_exp.task.control import VIEW, ControllerView
from lunar_exp.task.impact import measure as impact_measure, windowed
from lunar_exp.task.rewards import RewardFunction, StepContext
from lunar_exp.task.signals import Signals, extract
from lunar_exp.task.terminations import CAUSE, Limits, TerminationContext, failure_cause

PHASES = ("contact_preparation", "energy_dissipation", "stabilization")

# What the critic may see beyond the policy's observation (algo.critic_inputs=privileged;
# asymmetric actor-critic, Pinto et al. 2018): the task's own state that decides the return
# to come (the success bonus paid already, how far the stability window has held, the time
# left before truncation, touchdown), and the episode's drawn parameters no observation shows
# before the feet carry load (sim/episode.Episode). Never the policy's input.
CRITIC_TASK_STATE = ("landed", "window_progress", "time_fraction", "touched")
_EPISODE_READERS = {   # name -> its value read off a sim/episode.Episode, in CRITIC_EPISODE order
    "total_mass": lambda e: e.total_mass, "inertia_scale": lambda e: e.inertia_scale,
    "com_offset_x": lambda e: e.com_offset[0], "com_offset_y": lambda e: e.com_offset[1],
    "slope": lambda e: e.slope, "protrusion_count": lambda e: e.protrusion_count,
    "friction_angle": lambda e: e.friction_angle,
    "stiffness_modulus": lambda e: e.stiffness_modulus,
}
CRITIC_EPISODE = tuple(_EPISODE_READERS)
CRITIC_STATE = CRITIC_TASK_STATE + CRITIC_EPISODE


def episode_parameters(episodes) -> np.ndarray:
    """sim/episode.Episode objects -> their CRITIC_EPISODE values (len, 8)."""
    return np.array([[read(e) for read in _EPISODE_READERS.values()] for e in episodes],
                    dtype=np.float64)

# Per-step diagnostics every stepper reports beside the observations (name -> dtype kind).
DIAGNOSTICS = {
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
    obs: np.ndarray          # (B, size) float32, in the task's observations.ObservationLayout
    reward: np.ndarray
    terms: dict
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict               # DIAGNOSTICS


class LandingLogic:
    """layout: the model's sensordata layout; legs: its sim/model.LegGeometry (the classical
    controller's kinematics, read when task.action.base=impedance)."""

    def __init__(self, cfg, layout: SensorLayout, batch: int, legs=None):
        # Plain attribute copies of the config read in the hot path: OmegaConf attribute
        # access costs ~20 % of a batched step.
        self.task_cfg = plain(cfg.task)
        self.gravity = float(cfg.env.gravity)
        self.limits = Limits.from_config(cfg)
        self.impact = impact_measure(cfg.task.impact_measure)
        self.impact_window = cfg.task.impact_window
        self.layout = layout
        self.B = batch
        self.dt = cfg.env.control_timestep
        self.substeps = substeps(cfg.env)
        self.episode_steps = int(cfg.env.episode_steps)
        self.window_steps = int(round(cfg.task.success.window / self.dt))
        self.q_nom = R.nominal_posture(cfg.robot)
        self.q_range = R.joint_ranges(cfg.robot)
        self.reward_fn = RewardFunction(cfg.reward, self.dt)
        self.body_size = tuple(cfg.robot.body.size)
        k = cfg.env.protrusions.max_count
        self.tilt = np.tile(np.eye(3), (batch, 1, 1))
        self.rocks = np.zeros((batch, k, 4))
        self.episode_params = np.zeros((batch, len(CRITIC_EPISODE)))
        self.obs_layout = O.layout_of(cfg.task.observation)
        if legs is None and cfg.task.action.base != "nominal":
            raise ValueError("task.action.base=impedance: LandingLogic needs the model's legs")
        self.action_map = action_map(cfg, legs)
        self.action_size = action_size(cfg)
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
        self.landed = np.zeros(B, dtype=bool)   # the success window has held this episode
        self.td_speed = np.zeros(B)       # |v_n| at first touchdown
        self.td_clearance = np.zeros(B)
        self.max_stroke = np.zeros(B)
        self.phase = np.zeros(B, dtype=np.int64)
        self.min_clearance = np.full(B, np.inf)
        self.step_force = np.zeros((B, 4))   # mean foot normal force over the last step
        self.step_specific_force = np.zeros((B, 3))   # mean accelerometer reading, world
        self.view = ControllerView.of(**{k: np.zeros((B, n)) for k, n in VIEW.items()})
        self._mapped = None       # (action, applied action) of this step's joint_targets

    def applied_action(self, action: np.ndarray) -> np.ndarray:
        """The policy's action in [-1, 1] -> the joint action applied (action_map), from the
        controller view of the state the policy acted on."""
        a = np.clip(action, -1.0, 1.0)
        if self.action_map is None:
            return a
        return self.action_map(self.view, a)

    def joint_targets(self, action: np.ndarray) -> np.ndarray:
        """Policy action in [-1, 1] -> joint-space PD targets, inside the joint ranges. Every
        stepper's actions pass here: a wrong shape or a non-finite value is refused (a NaN
        would reach the PD and make the reward NaN), as are complex values."""
        action = as_actions(action)
        if action.shape != (self.B, self.action_size):
            raise ValueError(f"action of shape {action.shape}: expected ({self.B}, {self.action_size})")
        if not np.isfinite(action).all():
            rows = np.flatnonzero(~np.isfinite(action).all(-1)).tolist()
            raise ValueError(f"action: non-finite values in env rows {rows}; actions must be "
                             "finite numbers in [-1, 1]")
        a = self.applied_action(action)
        self._mapped = (action.copy(), a)      # step() reads it: the base law runs once a step
        act = self.task_cfg.action
        if act.residual:
            q = self.q_nom + math.radians(act.scale_deg) * a
        else:
            lo, hi = self.q_range[:, 0], self.q_range[:, 1]
            q = 0.5 * (lo + hi) + 0.5 * (hi - lo) * a
        return np.clip(q, self.q_range[:, 0], self.q_range[:, 1])

    def reset(self, rows: np.ndarray, sensordata: np.ndarray, episodes) -> np.ndarray:
        """Start episodes in `rows` (int indices): `episodes` their sim/episode.Episode draws,
        sensordata (len(rows), nsensordata) of the initial state. Returns the observations of
        those rows."""
        self._mapped = None
        for name in ("step_count", "peak_lin", "peak_ang", "stable_steps", "td_speed",
                     "td_clearance", "max_stroke", "phase"):
            getattr(self, name)[rows] = 0
        self.prev_action[rows] = 0.0
        self.touched[rows] = False
        self.landed[rows] = False
        self.tilt[rows] = np.stack([e.tilt for e in episodes])
        self.rocks[rows] = np.stack([e.rocks for e in episodes])
        self.episode_params[rows] = episode_parameters(episodes)
        sig = extract(self.layout, sensordata[:, None], self.gravity)
        self.step_force[rows] = sig.foot_force[:, 0]
        self.step_specific_force[rows] = self._specific_force(sig)
        geo = self._geometry(sig, rows)
        self.min_clearance[rows] = geo.clearance
        return self._observe(sig, geo, rows)

    def critic_state(self) -> np.ndarray:
        """CRITIC_STATE of every env now (B, 12) float32: after a step, the state its
        observation shows; after a reset, the new episode's."""
        task = np.stack([self.landed, np.minimum(self.stable_steps / self.window_steps, 1.0),
                         self.step_count / self.episode_steps, self.touched], -1)
        return np.concatenate([task, self.episode_params], -1).astype(np.float32)

    def observe_now(self, rows, sensordata: np.ndarray) -> np.ndarray:
        """Observations of `rows` from a reading of the current state (len(rows), nsensordata),
        e.g. after mj_forward; the step statistics (peaks, mean foot force) are the task's.
        Between steps this is what the last step returned."""
        sig = extract(self.layout, sensordata[:, None], self.gravity)
        return self._observe(sig, self._geometry(sig, rows), rows)

    # ---- one control step --------------------------------------------------------------
    def _geometry(self, sig: Signals, rows) -> G.Geometry:
        return G.terrain_geometry(sig.pos, sig.quat, sig.lin_vel, sig.foot_pos, self.tilt[rows],
                                  self.rocks[rows], self.body_size)

    def _contact(self, sig: Signals) -> np.ndarray:
        return sig.foot_force[:, -1] > self.task_cfg.observation.contact_force_threshold

    def _specific_force(self, sig: Signals) -> np.ndarray:
        """(B, 3) the mean over the reading's substeps of what an accelerometer on the body
        reads: a - g (world frame), 0 in free fall, +g up at rest."""
        return sig.lin_acc.mean(1) + np.array([0.0, 0.0, self.gravity])

    def _observe(self, sig: Signals, geo: G.Geometry, rows) -> np.ndarray:
        contact = self._contact(sig)
        joint_dev = sig.joint_pos - self.q_nom
        if self.action_map is not None:       # the controller reads the terrain frame, always
            view = ControllerView.of(clearance=geo.clearance, roll_pitch=geo.roll_pitch,
                                     ang_vel=sig.ang_vel, joint_dev=joint_dev,
                                     joint_vel=sig.joint_vel, contact=contact)
            for k in VIEW:
                getattr(self.view, k)[rows] = getattr(view, k)
        if self.task_cfg.observation.frame == "world":
            # Ablation: the same quantities in the world frame (no terrain awareness).
            geo = G.world_geometry(geo, sig.pos, sig.lin_vel, self.body_size)
        return self.obs_layout.observe(O.ObservationContext(
            geo=geo, sig=sig, joint_dev=joint_dev, contact=contact,
            step_force=self.step_force[rows], peak_lin_acc=self.peak_lin[rows],
            peak_ang_acc=self.peak_ang[rows],
            specific_force=self.step_specific_force[rows]))

    def _touchdown(self, sig: Signals, geo: G.Geometry):
        """Touchdown bookkeeping: first-contact speed and clearance, leg stroke since, the
        minimum clearance and the phase label."""
        thr = self.task_cfg.observation.contact_force_threshold
        touch_now = (sig.foot_force > thr).any(axis=(1, 2))
        first = touch_now & ~self.touched
        self.td_speed[first] = np.abs(geo.v_n[first])
        self.td_clearance[first] = geo.clearance[first]
        self.touched |= touch_now
        self.max_stroke = np.where(self.touched, np.maximum(
            self.max_stroke, self.td_clearance - geo.clearance), 0.0)
        self.min_clearance = np.minimum(self.min_clearance, geo.clearance)
        self.phase = phase_update(self.phase, self.touched, geo.v_n,
                                  self.task_cfg.phases.rest_velocity)

    def step(self, action: np.ndarray, sensordata: np.ndarray) -> StepResult:
        """action (B, A): the policy's, as given to joint_targets for this step (the rewards read
        the joint action it mapped that to); sensordata (B, S, nsensordata)."""
        t = self.task_cfg
        rows = slice(None)
        sig = extract(self.layout, sensordata, self.gravity)
        geo = self._geometry(sig, rows)
        self.step_count += 1

        # Step peaks over every physics substep (impacts last a few milliseconds) or over the
        # control step's mean acceleration (task.impact_window).
        thr = t.observation.contact_force_threshold
        touched = self.touched[:, None] | np.logical_or.accumulate(
            (sig.foot_force > thr).any(-1), axis=1)                 # (B, S) since touchdown
        lin = windowed(sig.lin_acc, self.impact_window)
        self.substep_lin_acc = self.impact(lin, geo.n, touched)       # (B, S), analysis
        step_lin = self.substep_lin_acc.max(1)
        step_ang = np.linalg.norm(windowed(sig.ang_acc, self.impact_window), axis=-1).max(1)
        new_lin, new_ang = np.maximum(self.peak_lin, step_lin), np.maximum(self.peak_ang, step_ang)
        growth_lin, growth_ang = new_lin - self.peak_lin, new_ang - self.peak_ang
        self.peak_lin, self.peak_ang = new_lin, new_ang
        self.step_force = sig.foot_force.mean(1)
        self.step_specific_force = self._specific_force(sig)
        self._touchdown(sig, geo)

        cause = failure_cause(TerminationContext(sig, geo, step_lin, step_ang), self.limits)
        failed = cause > 0
        contact = self._contact(sig)
        stable = S.stable(geo, sig.ang_vel, contact.mean(-1), t.success)
        self.stable_steps = S.hold_window(self.stable_steps, stable, self.touched)
        buffered = S.buffering_sufficient(self.touched, self.max_stroke, self.td_speed,
                                          t.limits.lin_acc.limit, t.buffering.stroke_fraction,
                                          t.buffering.min_stroke)
        # Success is an event, the first step the window holds (the bonus is paid once); the
        # episode has landed from then on unless it fails (with success.terminate=false it
        # runs on to the time limit).
        succeeded = S.succeeded(self.stable_steps, self.window_steps, buffered, failed) & ~self.landed
        self.landed |= succeeded
        landed = self.landed & ~failed
        cause[landed] = CAUSE["success"]
        terminated = failed | (succeeded & bool(t.success.terminate))
        truncated = (self.step_count >= self.episode_steps) & ~terminated
        cause[truncated & ~landed] = CAUSE["time_limit"]

        # The rewards read the joint action as applied (action_map: with a base controller,
        # its part too): the same landing is rewarded the same, whichever part commanded it.
        mapped, self._mapped = self._mapped, None
        a = mapped[1] if mapped is not None and np.array_equal(mapped[0], action) \
            else self.applied_action(action)
        lim = t.limits
        ctx = StepContext(
            step_lin_acc=step_lin, step_ang_acc=step_ang, peak_lin_growth=growth_lin,
            peak_ang_growth=growth_ang, peak_lin_acc=self.peak_lin, peak_ang_acc=self.peak_ang,
            lin_limit=lim.lin_acc.limit, lin_abort=lim.lin_acc.abort,
            ang_limit=lim.ang_acc.limit, ang_abort=lim.ang_acc.abort,
            v_n=geo.v_n, v_t=geo.v_t, roll_pitch=geo.roll_pitch, ang_vel=sig.ang_vel,
            clearance=geo.clearance, joint_dev=sig.joint_pos - self.q_nom,
            joint_vel=sig.joint_vel, torque=sig.torque.mean(1), action=a,
            prev_action=self.prev_action, contact=contact, foot_force=self.step_force,
            done=terminated | truncated, failed=failed, succeeded=succeeded)
        reward, terms = self.reward_fn(ctx)
        if not np.isfinite(reward).all():
            bad = next(k for k, v in terms.items() if not np.isfinite(v).all())
            raise FloatingPointError(f"non-finite reward term {bad!r}: its inputs should be finite "
                                     "(the physics guard ends diverged episodes)")
        obs = self._observe(sig, geo, rows)
        self.prev_action = a

        rpd = np.degrees(geo.roll_pitch)
        info = {
            "step_lin_acc": step_lin, "step_ang_acc": step_ang,
            "peak_lin_acc": self.peak_lin.copy(), "peak_ang_acc": self.peak_ang.copy(),
            "clearance": geo.clearance, "min_clearance": self.min_clearance.copy(),
            "base_height": sig.pos[:, 2] - geo.points[:, :, 2].mean(1),
            "compression": self.max_stroke.copy(), "roll": rpd[:, 0], "pitch": rpd[:, 1],
            "ang_vel_norm": np.linalg.norm(sig.ang_vel, axis=-1), "v_n": geo.v_n,
            "contact_count": contact.sum(-1), "phase": self.phase.copy(),
            "cause": cause, "success": landed, "buffered": buffered,
        }
        return StepResult(obs, reward, terms, terminated, truncated, info)
