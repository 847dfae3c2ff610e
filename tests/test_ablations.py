import pytest

from lunar_exp.config import compose
from lunar_exp.task.rewards import RewardFunction
from lunar_exp.validate import validate

PEAK_TERMS = {"lin_acc_barrier", "ang_acc_barrier", "step_peak_lin_acc", "step_peak_ang_acc",
              "peak_growth_lin", "peak_growth_ang", "terminal_peak_lin", "terminal_peak_ang"}


def active(cfg):
    return set(RewardFunction(cfg.reward, 0.02).terms)


@pytest.mark.parametrize("variant", ["paper", "no_peak", "no_barrier", "no_peak_growth",
                                     "no_gating", "world_frame", "no_dr", "end_to_end"])
def test_every_ablation_composes_and_validates(variant):
    validate(compose([f"reward={variant}"]))


def test_ablations_change_what_they_say():
    paper = active(compose([]))
    assert paper - active(compose(["reward=no_peak"])) == PEAK_TERMS
    assert paper - active(compose(["reward=no_barrier"])) == {"lin_acc_barrier", "ang_acc_barrier"}
    assert paper - active(compose(["reward=no_peak_growth"])) == {"peak_growth_lin", "peak_growth_ang"}
    g = compose(["reward=no_gating"]).reward.terms
    assert not g.attitude.params.gated and g.attitude.weight == -30.0
    assert compose(["reward=world_frame"]).task.observation.frame == "world"
    assert compose(["reward=no_dr"]).randomization.total_mass.distribution == "fixed"
    assert compose(["reward=end_to_end"]).task.action.residual is False
    for v in ("world_frame", "no_dr", "end_to_end"):
        assert active(compose([f"reward={v}"])) == paper


def test_ablations_remove_from_the_default_reward():
    """Each variant is the default reward (peak_led's scalings) minus what it names."""
    base = compose([]).reward.terms
    for v in ("no_peak_growth", "no_gating", "world_frame", "no_dr", "end_to_end"):
        terms = compose([f"reward={v}"]).reward.terms
        assert terms.torque_effort == base.torque_effort and \
            terms.height_barrier == base.height_barrier, v
