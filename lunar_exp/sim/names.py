"""Every MJCF name the code refers to. Nothing else indexes the model by raw id."""

LEGS = ("fl", "fr", "rl", "rr")
# Side signs (x forward, y left) of each leg's hip at the body's bottom corners.
LEG_SIGNS = {"fl": (1, 1), "fr": (1, -1), "rl": (-1, 1), "rr": (-1, -1)}
JOINT_KINDS = ("hip_roll", "hip_pitch", "knee_pitch")
JOINTS = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)
N_JOINTS = len(JOINTS)          # = the action size

TORSO = "torso"
TORSO_GEOM = "torso_geom"
IMU_SITE = "imu"
TORSO_TOUCH_SITE = "torso_touch"


def actuator(joint: str) -> str:
    return f"{joint}_motor"


def knee_drive(leg: str) -> str:
    """Fixed tendon q_hip_pitch + q_knee: the PFBM knee motor sits at the hip."""
    return f"{leg}_knee_drive"


def spring(leg: str) -> str:
    return f"{leg}_knee_spring"


def foot_body(leg: str) -> str:
    return f"{leg}_foot"


def pad_body(leg: str) -> str:
    """The pad below the ankle, on the regolith's sinkage slide (when the soil compacts)."""
    return f"{leg}_pad"


def sinkage_joint(leg: str) -> str:
    return f"{leg}_sinkage"


def foot_geom(leg: str) -> str:
    return f"{leg}_foot_geom"


def foot_touch_site(leg: str) -> str:
    """The volume whose contacts the foot's touch sensor sums."""
    return f"{leg}_foot_touch"


def foot_site(leg: str) -> str:
    """The centre of the pad's sole, axes the pad's (z normal to the sole, up)."""
    return f"{leg}_sole"


def leg_ft_site(leg: str) -> str:
    """The leg's six-axis force/torque sensor, at its mount on the body (the hip-roll axis).
    Its frame is the hip's: x along the leg's plane of motion, outward from the body; z the
    body's up. It reads the wrench that the leg puts on the body, compression FZ > 0 (MuJoCo's
    force/torque sensors read the parent's wrench on the child: analysis/tables negates it)."""
    return f"{leg}_leg_ft"


# Sensor names (one home; the task reads sensordata through these).
S_POS = "torso_pos"
S_QUAT = "torso_quat"
S_LINVEL = "torso_linvel"          # world frame
S_ANGVEL = "torso_gyro"            # body frame
S_LINACC = "torso_linacc"          # world frame, includes gravity (subtract g)
S_ANGACC = "torso_angacc"          # world frame
S_ACCEL = "torso_accelerometer"    # body frame IMU, includes gravity
S_TORSO_TOUCH = "torso_touch"


def s_jointpos(j: str) -> str:
    return f"{j}_pos"


def s_jointvel(j: str) -> str:
    return f"{j}_vel"


def s_torque(j: str) -> str:
    return f"{j}_torque"


def s_foot_touch(leg: str) -> str:
    return f"{leg}_foot_normal_force"


def s_leg_force(leg: str) -> str:
    return f"{leg}_leg_force"


def s_leg_torque(leg: str) -> str:
    return f"{leg}_leg_moment"


def s_foot_pos(leg: str) -> str:
    return f"{leg}_foot_pos"


def sensors():
    """Every sensor of the robot, in sensordata order: (name, MJCF kind, dimension, attributes).
    The MJCF builder adds exactly these, and a SensorLayout can be made from this table
    without compiling a model (tests do)."""
    site = dict(objtype="site", objname=IMU_SITE)
    table = [(S_POS, "framepos", 3, site), (S_QUAT, "framequat", 4, site),
             (S_LINVEL, "framelinvel", 3, site), (S_ANGVEL, "gyro", 3, dict(site=IMU_SITE)),
             (S_LINACC, "framelinacc", 3, site), (S_ANGACC, "frameangacc", 3, site),
             (S_ACCEL, "accelerometer", 3, dict(site=IMU_SITE)),
             (S_TORSO_TOUCH, "touch", 1, dict(site=TORSO_TOUCH_SITE))]
    for j in JOINTS:
        table += [(s_jointpos(j), "jointpos", 1, dict(joint=j)),
                  (s_jointvel(j), "jointvel", 1, dict(joint=j)),
                  (s_torque(j), "actuatorfrc", 1, dict(actuator=actuator(j)))]
    for leg in LEGS:
        table += [(s_foot_touch(leg), "touch", 1, dict(site=foot_touch_site(leg))),
                  (s_leg_force(leg), "force", 3, dict(site=leg_ft_site(leg))),
                  (s_leg_torque(leg), "torque", 3, dict(site=leg_ft_site(leg))),
                  (s_foot_pos(leg), "framepos", 3, dict(objtype="site", objname=foot_site(leg)))]
    return table


TERRAIN_BODY = "terrain"
TERRAIN_PLANE = "terrain_plane"


def protrusion(i: int) -> str:
    return f"protrusion_{i}"
