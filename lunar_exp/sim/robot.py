"""The lunar quadruped as a composer Entity, built from conf/robot (Table 1 and the PD table).

The model is built in code rather than kept as an XML file so that each number of the paper
lives once, in conf/robot/paper.yaml; `python -m lunar_exp.sim.robot` writes the resolved MJCF
for reading or for MuJoCo's viewer.

Leg kinematics (same for every leg, in the leg's hip frame; rear hips are turned 180 deg about
z so that front knees point forward and rear knees backward, a symmetric lander stance):
  hip_roll  about +x (the leg's outward-forward axis),
  hip_pitch about -y: at 0 the thigh is horizontal, negative lowers it,
  knee_pitch about -y: at 0 the shank continues the thigh, negative folds it down.
The knee motor sits at the hip and drives the shank through the parallel four-bar mechanism
(PFBM): its actuator acts on the fixed tendon q_hip_pitch + q_knee (the shank's angle to the hip
link), so the motor torque acts on both joints as a parallelogram does. A tension-only spring
runs from the thigh to a lever behind the knee: folding the knee stretches it.
"""
from __future__ import annotations

import math

import numpy as np
from dm_control import composer, mjcf

from lunar_exp.sim import names as N
from lunar_exp.sim.robot_params import body_mass, box_inertia, spring_thigh_anchor

def build_mjcf(cfg, sinkage: float | None = None, timestep: float = 0.002) -> mjcf.RootElement:
    """cfg: the robot config group; sinkage: the deepest the regolith compacts under a pad
    (m, env.soil.compaction.max_sinkage), None for a soil that does not compact; timestep:
    the physics timestep (s), which bounds how hard its yield can be."""
    leg = cfg.leg
    lx, ly, lz = cfg.body.size
    m_body = body_mass(cfg, cfg.total_mass)
    if m_body <= 0:
        raise ValueError(f"robot.total_mass={cfg.total_mass} kg is below the legs' own mass")
    root = mjcf.RootElement(model=cfg.name)
    root.compiler.angle = "radian"
    root.default.joint.limited = True
    # Contact bits: the terrain has conaffinity 1, the torso conaffinity 2. Leg geoms (contype
    # 1|2) hit the terrain and the torso, never each other; the torso (contype 1) hits the
    # terrain. A thigh starts inside the torso's corner, so torso-thigh pairs are excluded.
    root.default.geom.contype = 3
    root.default.geom.conaffinity = 0
    root.default.geom.rgba = (0.75, 0.72, 0.65, 1)

    torso = root.worldbody.add("body", name=N.TORSO)
    torso.add("inertial", pos=(0, 0, 0), mass=m_body, diaginertia=box_inertia(m_body, cfg.body.size))
    torso.add("geom", name=N.TORSO_GEOM, type="box", size=(lx / 2, ly / 2, lz / 2), mass=0,
              contype=1, conaffinity=2)
    torso.add("site", name=N.IMU_SITE, pos=(0, 0, 0), size=(0.02,))
    # Touch site a little larger than the body box: any body-terrain contact lies inside it.
    torso.add("site", name=N.TORSO_TOUCH_SITE, type="box",
              size=(lx / 2 + 0.01, ly / 2 + 0.01, lz / 2 + 0.01), rgba=(0, 0, 0, 0))

    ranges = cfg.joint_range_deg
    kp, kd, tmax = cfg.pd.kp, cfg.pd.kd, cfg.pd.torque_limit
    small = 1e-4  # inertia of point-like masses (motors), kg m^2
    motor = dict(damping=cfg.motor_damping, armature=cfg.motor_armature)
    pad = foot_pad(cfg)
    ankle = leg.ankle
    for name in N.LEGS:
        sx, sy = N.LEG_SIGNS[name]
        yaw = 0.0 if sx > 0 else math.pi
        hip = torso.add("body", name=f"{name}_hip",
                        pos=(sx * (lx / 2 - leg.hip_inset), sy * (ly / 2 - leg.hip_inset), -lz / 2),
                        quat=(math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)))
        # The hip link: the hip-pitch and knee motors sit on the pitch axis, hip_pitch_offset
        # outboard of the roll axis and the leg's sensor along it.
        pitch_axis = (leg.hip_pitch_offset, 0.0, 0.0)
        hip.add("inertial", pos=pitch_axis, mass=2 * leg.joint_mass, diaginertia=(small,) * 3)
        hip.add("joint", name=f"{name}_hip_roll", type="hinge", axis=(1, 0, 0),
                range=np.deg2rad(ranges.hip_roll), **motor)
        # Six-axis force/torque sensor at the leg's mount (see names.leg_ft_site).
        hip.add("site", name=N.leg_ft_site(name), size=(0.015,))
        if leg.hip_pitch_offset > 0:
            hip.add("geom", name=f"{name}_hip_link_geom", type="capsule", size=(leg.link_radius,),
                    fromto=(0, 0, 0, *pitch_axis), mass=0, contype=0, conaffinity=0)  # visual
        thigh = hip.add("body", name=f"{name}_thigh", pos=pitch_axis)
        thigh.add("joint", name=f"{name}_hip_pitch", type="hinge", axis=(0, -1, 0),
                  range=np.deg2rad(ranges.hip_pitch), **motor)
        root.contact.add("exclude", body1=torso, body2=thigh)
        thigh.add("geom", name=f"{name}_thigh_geom", type="capsule", size=(leg.link_radius,),
                  fromto=(0, 0, 0, leg.thigh_length, 0, 0), mass=leg.thigh_mass)
        spring_a = thigh.add("site", name=f"{name}_spring_thigh",
                             pos=(spring_thigh_anchor(cfg), 0, 0), size=(0.01,))
        shank = thigh.add("body", name=f"{name}_shank", pos=(leg.thigh_length, 0, 0))
        shank.add("joint", name=f"{name}_knee_pitch", type="hinge", axis=(0, -1, 0),
                  range=np.deg2rad(ranges.knee_pitch))
        shank.add("geom", name=f"{name}_shank_geom", type="capsule", size=(leg.link_radius,),
                  fromto=(0, 0, 0, leg.shank_length, 0, 0), mass=leg.shank_mass)
        # The spring's shank anchor sits on a lever behind the knee pivot.
        spring_b = shank.add("site", name=f"{name}_spring_shank", pos=(-cfg.spring.shank_anchor, 0, 0),
                             size=(0.01,))
        foot = shank.add("body", name=N.foot_body(name), pos=(leg.shank_length, 0, 0))
        for axis_name, axis in (("pitch", pad["y"]), ("roll", pad["x"])):
            foot.add("joint", name=f"{name}_ankle_{axis_name}", type="hinge", axis=axis,
                     range=np.deg2rad([-ankle.range_deg, ankle.range_deg]),
                     stiffness=ankle.stiffness, damping=ankle.damping)
        foot.add("geom", name=f"{name}_ankle_geom", type="capsule", size=(0.02,), mass=0,
                 fromto=(0, 0, 0, *pad["top"]), contype=0, conaffinity=0)  # visual only
        if sinkage is not None:
            # The regolith's plastic compaction under the pad (docs/formulation.md, "Regolith
            # that compacts"): a slide along the pad's axis, pushed up towards the ankle as the
            # soil yields. Its yield force (frictionloss), hardening (a spring that the dry
            # friction holds: the pad comes back only where the spring exceeds load and yield
            # together) and viscosity (damping) are the soil's, written per episode
            # (sim.episode.apply_episode).
            foot = foot.add("body", name=N.pad_body(name))
            # Its dry friction as hard as the timestep allows (time constant two steps, critical
            # damping, impedance near 1): MuJoCo's default lets a 0.6 kg pad creep under its
            # own inertia at a small fraction of the yield force.
            foot.add("joint", name=N.sinkage_joint(name), type="slide", axis=pad["up"],
                     range=(0.0, sinkage), damping=0.0, frictionloss=0.0,
                     solreffriction=(2 * timestep, 1.0), solimpfriction=(0.99, 0.99, 0.001))
        foot.add("geom", name=N.foot_geom(name), type=leg.foot_shape, mass=leg.foot_mass,
                 size=pad["size"], pos=pad["centre"], quat=pad["quat"], rgba=(0.4, 0.4, 0.45, 1))
        # Touch site: the pad plus the depth a foot sinks, so every pad contact lies inside.
        foot.add("site", name=N.foot_touch_site(name), type="cylinder", pos=pad["centre"],
                 quat=pad["quat"], size=(leg.foot_radius * 1.05, leg.foot_thickness / 2 + 0.05),
                 rgba=(0, 0, 0, 0))
        foot.add("site", name=N.foot_site(name), pos=pad["sole"], quat=pad["quat"], size=(0.01,))

        spr = root.tendon.add("spatial", name=N.spring(name), stiffness=cfg.spring.stiffness,
                              springlength=(0.0, cfg.spring.free_length), rgba=(0.9, 0.3, 0.2, 1),
                              width=0.008)
        spr.add("site", site=spring_a)
        spr.add("site", site=spring_b)
        # The knee motor turns the shank's angle to the hip link: its rotor inertia and gearbox
        # friction sit on that coordinate (the tendon), not on the knee joint.
        drive = root.tendon.add("fixed", name=N.knee_drive(name), **motor)
        drive.add("joint", joint=f"{name}_hip_pitch", coef=1.0)
        drive.add("joint", joint=f"{name}_knee_pitch", coef=1.0)

        for kind in N.JOINT_KINDS:
            j = f"{name}_{kind}"
            target = {"tendon": N.knee_drive(name)} if kind == "knee_pitch" else {"joint": j}
            # MuJoCo's position actuator with kv and forcerange is clip(kp e - kd qdot, +-tmax)
            # at every physics step (exact with the Euler integrator): the paper's PD.
            root.actuator.add("position", name=N.actuator(j), kp=kp, kv=kd, ctrllimited=False,
                              forcelimited=True, forcerange=(-tmax, tmax), **target)

    for name, kind, _dim, attrs in N.sensors():
        root.sensor.add(kind, name=name, **attrs)
    return root


def foot_pad(cfg) -> dict:
    """Where the flat foot pad sits in the foot body's frame (the shank's, origin at the shank
    tip): its axis is the body's z at the nominal posture, so the sole is parallel to the body's
    bottom (the PFBM keeps the shank's angle to the body whatever the hip does), and the sole
    lies `ankle_height` below the shank tip. -> centre, top and sole points, geom quaternion."""
    deg = cfg.nominal_posture_deg
    shank_pitch = math.radians(deg.hip_pitch + deg.knee_pitch)   # shank angle in the hip frame
    down = -np.array([math.sin(shank_pitch), 0.0, math.cos(shank_pitch)])  # -z_hip, shank frame
    r, t = cfg.leg.foot_radius, cfg.leg.foot_thickness / 2
    sole = cfg.leg.ankle_height * down
    return {"sole": sole, "centre": sole - 0.5 * cfg.leg.foot_thickness * down,
            "top": sole - cfg.leg.foot_thickness * down,
            "quat": (math.cos(shank_pitch / 2), 0.0, math.sin(shank_pitch / 2), 0.0),
            "x": (math.cos(shank_pitch), 0.0, -math.sin(shank_pitch)), "y": (0.0, 1.0, 0.0),
            "up": tuple(-down),
            # A cylinder touches flat ground at up to four rim points, an ellipsoid (the
            # pad's radius and half thickness) at one (docs/throughput.md: its cost).
            "size": (r, t) if cfg.leg.foot_shape == "cylinder" else (r, r, t)}


class LunarQuadruped(composer.Entity):
    """The robot entity; the arena attaches it with a free joint."""

    def _build(self, robot_cfg, sinkage: float | None = None, timestep: float = 0.002):
        self._cfg = robot_cfg
        self._mjcf_root = build_mjcf(robot_cfg, sinkage, timestep)

    @property
    def mjcf_model(self):
        return self._mjcf_root


def main():  # pragma: no cover - convenience export
    import argparse

    from lunar_exp.config import compose

    p = argparse.ArgumentParser(description="Write the robot's resolved MJCF")
    p.add_argument("out", help="output XML path")
    p.add_argument("overrides", nargs="*")
    args = p.parse_args()
    cfg = compose(args.overrides)
    with open(args.out, "w") as f:
        f.write(build_mjcf(cfg.robot).to_xml_string())


if __name__ == "__main__":  # pragma: no cover
    main()
