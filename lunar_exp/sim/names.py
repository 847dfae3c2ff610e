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


def foot_geom(leg: str) -> str:
    return f"{leg}_foot_geom"


def foot_site(leg: str) -> str:
    return f"{leg}_foot_touch"


def foot_ft_site(leg: str) -> str:
    return f"{leg}_foot_ft"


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


def s_foot_force(leg: str) -> str:
    return f"{leg}_foot_force"


def s_foot_torque(leg: str) -> str:
    return f"{leg}_foot_moment"


def s_foot_pos(leg: str) -> str:
    return f"{leg}_foot_pos"


TERRAIN_BODY = "terrain"
TERRAIN_PLANE = "terrain_plane"


def protrusion(i: int) -> str:
    return f"protrusion_{i}"
