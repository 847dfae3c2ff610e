import os

os.environ.setdefault("MUJOCO_GL", "disable")
os.environ.setdefault("WANDB_SILENT", "true")

import pytest  # noqa: E402

from lunar_exp.config import compose  # noqa: E402


@pytest.fixture
def cfg():
    return compose([])


@pytest.fixture
def make_cfg():
    return lambda *overrides: compose(list(overrides))
