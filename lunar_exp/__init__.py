"""lunar_exp: RL soft landing of a lunar quadruped on sloped regolith.

Public API (lunar_exp.api): make_env, make_composer_env, load_policy."""
import os

# dm_control probes for a GL backend at import; a headless research box has none.
os.environ.setdefault("MUJOCO_GL", "disable")

__all__ = ["make_env", "make_composer_env", "load_policy"]


def __getattr__(name):
    # Lazy: `import lunar_exp.config` (Hydra, tests) does not pull in torch and MuJoCo.
    if name in __all__:
        from lunar_exp import api
        return getattr(api, name)
    raise AttributeError(f"module 'lunar_exp' has no attribute {name!r}")
