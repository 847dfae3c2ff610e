"""The regolith contact as the soil table gives it, measured on the standing robot, and a
landing on the steepest slope that does not creep."""
import numpy as np
import pytest

from lunar_exp.analysis.stance import landing, standing_stiffness
from lunar_exp.config import compose

FLAT = ["randomization=none", "env.slope=0", "env.protrusions.count=0"]


@pytest.mark.parametrize("friction_angle", [30.0, 37.5, 45.0])
@pytest.mark.parametrize("stiffness_modulus", [840.0, 2800.0])
def test_soil_stiffness_is_the_tables_at_every_friction(friction_angle, stiffness_modulus):
    ratio = standing_stiffness(compose(FLAT), friction_angle, stiffness_modulus)
    assert ratio == pytest.approx(1.0, abs=0.05)


def test_the_pyramidal_cone_would_couple_stiffness_to_friction():
    # Why env.solver.cone is elliptic: the same calibration on the pyramidal cone.
    cfg = compose(FLAT + ["env.solver.cone=pyramidal"])
    assert standing_stiffness(cfg, 30.0, 1500.0) > 3.0
    assert standing_stiffness(cfg, 45.0, 1500.0) == pytest.approx(1.0, abs=0.05)


def _slip_last_half_mm(cfg):
    r = landing(cfg, friction_angle=30.0, vertical_velocity=0.5)
    n = len(r["slip_speed"])
    return 1000 * (r["slip_speed"][n // 2:] * r["dt"]).sum(0)


def test_no_creep_on_the_steepest_slope_at_the_lowest_friction():
    # 8 s landing of the nominal posture on 8 deg, friction angle 30 deg (the table's low end):
    # slip at each foot's contact over the last 4 s.
    cfg = compose(["randomization=none", "env.slope=8", "env.protrusions.count=0"])
    assert (_slip_last_half_mm(cfg) < 1.0).all()
    # without the noslip pass the feet slide centimetres down the slope
    creep = _slip_last_half_mm(compose(["randomization=none", "env.slope=8",
                                        "env.protrusions.count=0", "env.solver.noslip_iterations=0"]))
    assert creep.max() > 10.0
