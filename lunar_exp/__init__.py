"""lunar_exp: RL soft landing of a lunar quadruped on sloped regolith."""
import os

# dm_control probes for a GL backend at import; a headless research box has none.
os.environ.setdefault("MUJOCO_GL", "disable")
