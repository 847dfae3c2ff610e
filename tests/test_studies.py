"""The studies (studies/) and the paper's experiments (experiments/): the study tooling
(studies/schedule.py) and a smoke run of every script, end to end on a tiny budget, writing
into a temporary folder (never into the committed results)."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from lunar_exp.config import compose
from lunar_exp.rl.impedance import ImpedancePolicy
from lunar_exp.task import observations as O
from impedance_inputs import IDENTITY, observations, pitch_slots

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = "policies/residual_rollout32k.pt"        # the shipped default policy
@pytest.fixture(scope="module")
def cfg():
    return compose(["policy=impedance"], config_name="evaluate")


def _provenance(path: Path) -> dict:
    from lunar_exp.results import read_provenance

    prov = read_provenance(path)
    assert prov is not None, f"{path}: no provenance"
    assert prov["status"] == "current"
    assert prov["date"] and prov["command"]
    return prov


def _result(out: Path, name: str) -> dict:
    """OUT/NAME.json, after checking that it and NAME.md carry their provenance."""
    _provenance(out / f"{name}.md")
    _provenance(out / f"{name}.json")
    return json.loads((out / f"{name}.json").read_text())


# ------------------------------------------------------------------ the study tooling

def test_the_contact_clock_counts_from_each_env_s_first_contact():
    from studies.schedule import ContactClock

    clock = ContactClock()
    seen = [clock(torch.tensor(t)) for t in ([False, False], [True, False], [False, False],
                                              [False, True], [True, True])]
    assert torch.stack(seen).tolist() == [[-1, -1], [0, -1], [1, -1], [2, 0], [3, 1]]
    clock.restart()
    assert clock(torch.tensor([False, True])).tolist() == [-1, 0]


def test_a_schedule_offsets_each_leg_from_its_first_contact(cfg):
    """ScheduledOffsets: no offset is the law itself; an offset follows its knots in the time
    since that env's first contact (the first knot's value before it, zero from `end` on) and
    lengthens only its leg, as the law's extension would."""
    from studies.schedule import ScheduledOffsets

    dt, knots, end = 0.02, (0.0, 0.04, 0.1), 0.2
    base = ImpedancePolicy(cfg, IDENTITY)                    # acts 0: the offset alone shows
    sched = ScheduledOffsets(base, knots, end, dt)
    rng = np.random.default_rng(3)
    obs = [observations(rng, n=2, contact=0.0) for _ in range(3)] + [observations(rng, n=2) for _ in range(10)]
    for o in obs:
        assert torch.equal(sched.act(o), base.act(o))
    e = np.zeros((2, 4, 3))
    e[0, 1] = [0.01, 0.02, -0.01]                   # env 0, leg 1
    e[1, 3] = [0.0, 0.03, 0.0]                      # env 1, leg 3
    sched.set_offsets(e)
    obs[1][1, O.LAYOUT["foot_contact"]] = 1.0         # env 1 touches at step 1, env 0 at step 3
    ext = base.ext.reshape(4, 2) / base.authority
    s = torch.tensor(pitch_slots()).reshape(4, 2)
    for k, o in enumerate(obs):
        a = sched.act(o)
        for env, leg, touch in ((0, 1, 3), (1, 3, 1)):
            tau = max(k - touch, 0) * dt
            want = np.interp(tau, [*knots, end], [*e[env, leg], 0.0])
            torch.testing.assert_close(a[env, s[leg]], ext[leg] * want, rtol=1e-5, atol=1e-6)
            others = [i for i in range(4) if i != leg]
            assert torch.all(a[env, s[others]] == 0)
    with pytest.raises(ValueError, match="offsets"):
        sched.set_offsets(np.zeros((2, 4, 4)))
    with pytest.raises(ValueError, match="increase"):
        ScheduledOffsets(base, (0.0, 0.1), 0.05, dt)


def test_the_study_tooling_left_the_package():
    import lunar_exp.rl.impedance as impedance

    assert not hasattr(impedance, "ScheduledOffsets")
    assert not hasattr(impedance, "ContactClock")


# ------------------------------------------------------------------ smoke runs of the studies
# Each runs the study's main() in this process on a tiny budget (one or two episodes, one
# worker: no spawned processes), its results and caches in tmp_path.

@pytest.mark.slow
@pytest.mark.parametrize("family", ["gains", "schedule"])
def test_oracle_smoke(tmp_path, family):
    from studies import oracle

    oracle.main(["--family", family, "--episodes", "1", "--population", "2", "--generations",
                 "1", "--control-episodes", "1", "--neighbours", "2", "--workers", "1",
                 "--checkpoint", "", "--out", str(tmp_path), "--runs", str(tmp_path)])
    r = _result(tmp_path, f"oracle_{family}")
    assert len(r["episodes"]) == 1 and set(r["summary"]) == {"oracle", "impedance", "nominal"}
    # the oracle keeps the tuned point unless it finds better: never worse than the tuned law
    e = r["episodes"][0]
    assert e["oracle"]["peak_lin_acc"] <= e["tuned"]["peak_lin_acc"] + 1e-9
    assert (tmp_path / f"oracle_{family}" / "episodes.json").is_file()


@pytest.mark.slow
def test_late_oracle_smoke(tmp_path):
    from studies import late_oracle

    late_oracle.main(["--family", "gains", "--episodes", "1", "--delays", "start,0",
                      "--neighbours", "2", "--population", "2", "--workers", "1",
                      "--out", str(tmp_path), "--runs", str(tmp_path)])
    r = _result(tmp_path, "late_oracle_gains")
    assert r["setup"]["source"] == "studies/results/oracle_gains.json"
    assert {"oracle from the start", "oracle from contact + 0 steps"} <= set(r["summary"])


@pytest.mark.slow
def test_scheduled_gains_smoke(tmp_path):
    from studies import scheduled_gains

    scheduled_gains.main(["--fit-episodes", "3", "--episodes", "4", "--out", str(tmp_path)])
    r = _result(tmp_path, "scheduled_gains")
    assert r["setup"]["fitted_episodes"] == 3 and r["setup"]["held_out_episodes"] == [3, 4]
    assert set(r["laws"]) == {"tuned", "oracle mean (one law)", "scheduled on o_0"}
    assert r["laws"]["tuned"]["over_tuned"] == 1.0


@pytest.mark.slow
def test_touchdown_lengths_smoke(tmp_path):
    from studies import touchdown_lengths

    touchdown_lengths.main(["--fit-episodes", "2", "--episodes", "3", "--out", str(tmp_path)])
    r = _result(tmp_path, "touchdown_lengths")
    assert r["setup"]["fitted_samples"] == 8                  # 2 episodes x 4 legs
    assert "oracle's touchdown lengths, episodes 0-1 (the oracle's)" in r["laws"]


@pytest.mark.slow
def test_impact_bound_smoke(tmp_path):
    from studies import impact_bound

    impact_bound.main(["--episodes", "1", "--scenario", "tc1", "--max-steps", "40",
                       "--checkpoint", SHIPPED, "--out", str(tmp_path)])
    r = _result(tmp_path, "impact_bound_tc1")
    assert len(r["policies"]) == 3
    for p in r["policies"].values():
        s = p["summary"]
        assert s["bound_strike"]["median"] <= s["peak"]["median"] or s["success"] < 1


@pytest.mark.slow
def test_impact_window_smoke(tmp_path):
    from studies import impact_window

    impact_window.main(["--checkpoints", "", "--scenarios", "tc1", "--episodes", "1",
                        "--parallel", "1", "--out", str(tmp_path)])
    r = _result(tmp_path, "impact_window")
    assert {(x["policy"], x["window"]) for x in r["results"]} == {
        (p, w) for p in ("nominal", "impedance") for w in impact_window.WINDOWS}


@pytest.mark.slow
def test_peak_sources_smoke(tmp_path):
    from studies import peak_sources

    peak_sources.main(["--episodes", "1", "--variants", "as configured", "--out", str(tmp_path)])
    r = _result(tmp_path, "peak_sources")
    assert [x["policy"] for x in r["rows"]] == ["nominal", "impedance", "stroke-scheduled"]


@pytest.mark.slow
def test_reward_alignment_smoke(tmp_path):
    from studies import reward_alignment

    reward_alignment.main(["--episodes", "1", "--variant", "peak_led", "--policy", "nominal",
                           "--policy", "impedance", "--out", str(tmp_path)])
    r = _result(tmp_path, "reward_alignment")
    assert list(r["table"]) == ["peak_led"]
    assert set(r["table"]["peak_led"]["policies"]) == {"nominal", "impedance"}


def test_settling_smoke(tmp_path):
    from studies import settling

    settling.main(["--limit", "2", "--steps", "15", "--out", str(tmp_path)])
    rows = json.loads((tmp_path / "settling.json").read_text())["rows"]
    assert [r["robot.leg.foot_shape"] for r in rows] == ["cylinder", "ellipsoid"]
    assert all(len(r["touchdowns"]) == 4 and r["fz_peak_n"] > 0 for r in rows)


def test_residual_size_smoke(tmp_path):
    from studies import residual_size

    residual_size.main(["--checkpoint", SHIPPED, "--scenarios", "tc1", "--episodes", "1",
                        "--steps", "20", "--out", str(tmp_path)])
    r = _result(tmp_path, "residual_size")
    assert 0.0 <= r["scenarios"]["tc1"]["mean_abs"] <= 1.0


@pytest.mark.slow
def test_checkpoint_selection_smoke(tmp_path):
    from studies import checkpoint_selection

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    for name in ("iter_000002.pt", "final.pt"):
        shutil.copy(ROOT / SHIPPED, run / "checkpoints" / name)
    checkpoint_selection.main([str(run), "--val", "1", "--test", "1", "--scenarios", "tc1",
                               "--val-scenario", "1", "--test-scenario", "1",
                               "--out", str(tmp_path / "out")])
    r = _result(tmp_path / "out", "checkpoint_selection")
    entry = next(iter(r["runs"].values()))
    picks = entry["picks"]
    assert set(picks) == {*checkpoint_selection.RULES, "worst_margin"} and picks["final"] == "final"
    assert set(entry["test_scenarios"][picks["worst_margin"]]) == {"tc1"}
    assert set(r["baselines"]["impedance"]["scenarios"]["tc1"]) == {"tune", "eval"}
    assert (run / "selection_cache.json").is_file()


def test_worst_margin_pick():
    """The pick is the checkpoint whose worst scenario is furthest under the controller, not
    the one softest on the envelope; a checkpoint that fails a scenario's success is passed over."""
    from studies.checkpoint_selection import margin, pick_worst_margin

    def sc(peak, success=1.0):
        return {"median_peak_lin": peak, "success": success}

    ctrl = {"random": sc(2.0), "tc1": sc(1.0)}
    val = {"a": {"random": sc(1.0), "tc1": sc(1.2)},           # -20 % on tc1
           "b": {"random": sc(1.8), "tc1": sc(0.9)},           # +10 % on both
           "c": {"random": sc(1.0), "tc1": sc(0.5, 0.5)}}      # softest, but lands half
    assert margin(val["b"], ctrl) == pytest.approx(0.1)
    assert pick_worst_margin(val, ctrl, 0.95) == "b"
    assert pick_worst_margin({"a": val["a"]}, ctrl, 0.95) == "a"


def _scaling_state(path: Path, peaks: dict, hashes: dict, controller: dict) -> Path:
    """An ablation study's state.json as experiments.ablation writes it once scored: one
    `full` run per seed (its median peak per scenario) and both baselines."""
    def sc(peak, h):
        return {"median_peak_lin": peak, "success": 1.0, "episodes": 4, "episodes_hash": h,
                "return": 1.0}

    def scored(p):
        return {s: sc(p[s], hashes[s]) for s in p}

    state = {"provenance": {"command": "python -m experiments.ablation X", "revision": "abc1234"},
             "study": {"overrides": ["reward.terms.joint_deviation.weight=-0.05"]},
             "runs": {f"full-s{s}": {"state": "finished", "scores": scored(p)}
                      for s, p in peaks.items()},
             "baselines": {"impedance": scored(controller), "nominal": scored(controller)}}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(state))
    return path


def test_reward_scaling_adds_arms_and_refuses_other_episodes(tmp_path, capsys):
    """An arm's cells are below the controller exactly where its median peak is lower; a
    second arm is added beside the first; a study scored on other test episodes is refused,
    naming the scenario, and leaves the recorded result as it was."""
    from studies import reward_scaling

    hashes = {"random": "r", "tc1": "a", "tc2": "b", "tc3": "c"}
    ctrl = {"random": 1.7, "tc1": 2.4, "tc2": 1.3, "tc3": 2.3}
    one = _scaling_state(tmp_path / "one" / "state.json",
                         {0: {"random": 1.5, "tc1": 2.0, "tc2": 1.4, "tc3": 2.2},
                          1: {"random": 1.6, "tc1": 2.5, "tc2": 1.2, "tc3": 2.1}}, hashes, ctrl)
    reward_scaling.main(["--arm", "A", "--state", str(one), "--out", str(tmp_path)])
    two = _scaling_state(tmp_path / "two" / "state.json",
                         {0: {"random": 1.0, "tc1": 1.0, "tc2": 1.0, "tc3": 1.0}}, hashes, ctrl)
    reward_scaling.main(["--arm", "B", "--state", str(two), "--out", str(tmp_path)])
    r = _result(tmp_path, "reward_scaling")
    assert r["arms"]["A"]["below_controller"] == {
        "0": {"random": True, "tc1": True, "tc2": False, "tc3": True},
        "1": {"random": True, "tc1": False, "tc2": True, "tc3": True}}
    assert r["arms"]["A"]["cells_below"] == "6 of 8" and r["arms"]["B"]["cells_below"] == "4 of 4"
    assert r["arms"]["A"]["revision"] == "abc1234"
    md = (tmp_path / "reward_scaling.md").read_text()
    assert "| A | 0 | **1.50** | **2.00** | 1.40 | **2.20** |" in md

    before = (tmp_path / "reward_scaling.json").read_text()
    other = _scaling_state(tmp_path / "other" / "state.json",
                           {0: {"random": 1.0, "tc1": 1.0, "tc2": 1.0, "tc3": 1.0}},
                           {**hashes, "tc2": "z"}, ctrl)
    with pytest.raises(SystemExit):
        reward_scaling.main(["--arm", "C", "--state", str(other), "--out", str(tmp_path)])
    assert "tc2 test episodes differ" in capsys.readouterr().err
    assert (tmp_path / "reward_scaling.json").read_text() == before


@pytest.mark.slow
def test_formulation_ablation_smoke(tmp_path):
    """One training run of 2,048 frames (the smoke preset: two batches of 1,024, the first
    seeding the normalizer) and its report."""
    from studies import formulation_ablation

    formulation_ablation.main(["--study", "paper_lr", "--seeds", "0", "--frames", "2048",
                               "--launcher", "basic", "--sweep-dir", str(tmp_path / "sweep"),
                               "--out", str(tmp_path), "+experiment=smoke", "eval.episodes=2",
                               "eval.every=1"])
    _provenance(tmp_path / "paper_lr" / "report.md")
    _provenance(tmp_path / "paper_lr" / "report.json")


# ------------------------------------------------------------------ the paper's experiments

@pytest.mark.slow
def test_drop_test_smoke(tmp_path):
    from experiments import drop_test

    drop_test.main(["--cases", "0.3:0", "--out", str(tmp_path), "env.episode_steps=50"])
    data = json.loads((tmp_path / "drop_test.json").read_text())
    assert _provenance(tmp_path / "drop_test.json")["config_hash"]
    (case,) = data["cases"]
    assert case["vertical_velocity"] == 0.3 and case["slope_deg"] == 0.0
    assert "| 0.3 | 0 deg |" in (tmp_path / "drop_test.md").read_text()
    assert _provenance(tmp_path / "drop_test.md")["revision"]


@pytest.mark.slow
def test_test_conditions_smoke(tmp_path):
    from experiments import test_conditions

    test_conditions.main(["--scenarios", "tc1", "--max-steps", "40", "--out", str(tmp_path)])
    r = _result(tmp_path, "test_conditions")
    assert list(r["deviation_pct"]) == ["tc1"] and r["torque_reading"] == "motor"
    test_conditions.main(["--scenarios", "tc1", "--max-steps", "40", "--out", str(tmp_path / "o"),
                          "--torque-reading", "output"])
    o = _result(tmp_path / "o", "test_conditions")
    assert o["torque_reading"] == "output"
    # the same landing: the speeds agree, the torques do not (the touchdown turns the drives)
    sim, osim = r["conditions"]["tc1"]["simulated"], o["conditions"]["tc1"]["simulated"]
    assert osim["hip_pitch"]["speed"] == sim["hip_pitch"]["speed"]
    assert osim["hip_pitch"]["torque"]["max"] != sim["hip_pitch"]["torque"]["max"]


def test_fidelity_criteria_hold_each_cell_to_its_bound():
    import copy

    from experiments import test_conditions as TC

    data = json.loads((Path(__file__).resolve().parents[1] / "experiments" / "results"
                       / "test_conditions.json").read_text())
    rows = {r["name"]: r for r in TC.criteria(data)}
    # per condition 8 pitch cells, FZ, FX, touchdowns; TC3 also hip roll and roll change
    assert len(rows) == 3 * 11 + 2
    edited = copy.deepcopy(data)
    cell = edited["deviation_pct"]["tc2"]["knee_pitch"]["speed"]
    cell["leg1"], cell["max"] = -29.9, 30.1
    feet = edited["conditions"]["tc1"]["touchdowns_ms"]["simulated"]
    feet[0] = [40.0, 50.0, 60.0]                 # three touchdowns, none lasting
    sim = edited["conditions"]["tc3"]["attitude_deg"]["max_deviation"]
    sim[1] = 7.05 * 1.49                         # the hardware's roll change, +49 %
    after = {r["name"]: r for r in TC.criteria(edited)}
    assert after["tc2 knee_pitch speed leg1"]["met"]
    assert not after["tc2 knee_pitch speed max"]["met"]
    assert not after["tc1 touchdowns"]["met"] and after["tc1 touchdowns"]["value"] == 3
    assert after["tc3 roll change"]["met"] and after["tc3 roll change"]["value"] == pytest.approx(49)
    md = TC.criteria_markdown(list(after.values()))
    assert "| tc2 knee_pitch speed max | +30.1 | 30 |" in md
    assert "tc2 knee_pitch speed leg1" not in md


@pytest.mark.slow
def test_fidelity_sensitivity_moves_one_value_at_a_time(tmp_path):
    from studies import fidelity_sensitivity as FS

    FS.main(["--keys", "robot.motor_armature", "--step", "0.1", "--set",
             "robot.motor_damping=0.5", "--workers", "1", "--max-steps", "30",
             "--out", str(tmp_path)])
    r = _result(tmp_path, "fidelity_sensitivity")
    points = [(p["key"], p["step"]) for p in r["points"]]
    assert points == [("robot.motor_armature", -0.1), ("robot.motor_armature", 0.1),
                      ("robot.motor_damping", None)]
    assert set(r["points"][0]["criteria"]) == set(r["identified"])
    # the armature moves the landing: some criterion reads differently a tenth of its range away
    assert r["points"][0]["criteria"] != r["identified"]
    with pytest.raises(SystemExit):
        FS.main(["--keys", "robot.no_such_key", "--out", str(tmp_path)])


def test_criteria_loss_is_zero_inside_every_bound_and_grows_outside():
    from experiments import identify as ID
    from studies import criteria_search as CS

    hw = ID.targets("tc1")
    inside = {**hw, "speed": hw["speed"] * 1.2, "torque": hw["torque"] * 0.8,
              "wrench": hw["wrench"] * 1.1, "touchdowns": 5, "rest_speed": 0.001}
    tie = CS.TIE * ID.loss(inside, hw)
    assert CS.criteria_loss(inside, hw) == pytest.approx(tie)
    assert all(abs(d) <= b for _, d, b in CS.cells(inside, hw))
    # every torque -40 %: the four pitch-torque cells (hip and knee, leg1 and max) 10 over
    low = {**inside, "torque": hw["torque"] * 0.6}
    assert CS.criteria_loss(low, hw) - CS.TIE * ID.loss(low, hw) == pytest.approx(4 * 0.1 ** 2)
    hops = {**inside, "touchdowns": 10}
    assert CS.criteria_loss(hops, hw) > CS.criteria_loss(inside, hw)


@pytest.mark.slow
def test_criteria_search_flies_its_best_point(tmp_path):
    from studies import criteria_search as CS

    CS.main(["--from-conf", "--evals", "2", "--max-steps", "20", "--out", str(tmp_path)])
    r = _result(tmp_path, "criteria_search_conf")
    assert r["search"]["evaluations"] == 2 and len(r["history"]) == 2
    cells = r["fitted_cells"]["tc1"]
    assert {c["name"] for c in cells} >= {"hip_pitch torque max", "FZ max"}
    assert all(isinstance(c["met"], bool) for c in cells)     # JSON booleans, not strings
    assert r["flown_criteria"] and "robot.gear_ratio" in r["values"]


@pytest.mark.slow
def test_test_conditions_run_a_checkpoint_on_the_action_mapping_it_was_trained_with(tmp_path):
    from experiments import test_conditions
    from lunar_exp.train import run

    # the default action is a residual about the controller; this one is about the posture
    run(compose(["+experiment=smoke", "wandb.mode=disabled", "eval.every=0",
                 "algo.total_frames=1024", "task.action.base=nominal"]), tmp_path / "run",
        progress=False)
    ckpt = tmp_path / "run" / "checkpoints" / "final.pt"
    test_conditions.main(["--policy", "checkpoint", "--checkpoint", str(ckpt), "--scenarios",
                          "tc1", "--max-steps", "10", "--out", str(tmp_path)])
    r = _result(tmp_path, "test_conditions")
    assert "task.action.base=nominal" in r["overrides"] and r["checkpoint"] == str(ckpt)
    assert list(r["deviation_pct"]) == ["tc1"]


@pytest.mark.slow
def test_flown_controller_sets_each_policy_beside_the_paper_s_own_simulation(tmp_path):
    from experiments import test_conditions
    from studies import flown_controller

    flown_controller.main(["--policy", "posture=nominal", "--policy", "pd=impedance",
                           "--scenarios", "tc1", "--max-steps", "10", "--out", str(tmp_path)])
    r = _result(tmp_path, "flown_controller")
    assert list(r["summary"]["tc1"]) == ["posture", "pd", "the paper's simulation"]
    paper = r["summary"]["tc1"]["the paper's simulation"]["hip_pitch"]["torque_nm"]
    assert paper == pytest.approx(100 * (81.73 / 75.69 - 1))        # conf/measured's pair
    # each policy flies as experiments/test_conditions flies it, whatever the study calls it
    for name, policy in (("posture", "nominal"), ("pd", "impedance")):
        test_conditions.main(["--policy", policy, "--scenarios", "tc1", "--max-steps", "10",
                              "--out", str(tmp_path / policy)])
        alone = _result(tmp_path / policy, "test_conditions")
        ours = _result(tmp_path / "flown_controller" / name, "test_conditions")
        assert ours["deviation_pct"] == alone["deviation_pct"]
    with pytest.raises(SystemExit):
        flown_controller.main(["--policy", "x=no/such.pt", "--out", str(tmp_path)])


@pytest.mark.slow
def test_phase_analysis_smoke(tmp_path):
    from experiments import phase_analysis

    phase_analysis.main(["--scenarios", "tc1", "--max-steps", "60", "--out", str(tmp_path)])
    r = _result(tmp_path, "phase_analysis")
    assert list(r) == ["provenance", "nominal/tc1"]
    assert (tmp_path / "phases_nominal_tc1.png").is_file()


@pytest.mark.slow
def test_tune_impedance_smoke(tmp_path):
    from experiments import tune_impedance

    out = tmp_path / "impedance_tuning.json"
    tune_impedance.main(["--evals", "1", "--starts", "0", "--refine", "0", "--episodes", "1",
                         "--out", str(out)])
    r = json.loads(out.read_text())
    assert _provenance(out)["config_hash"]
    assert set(r["best"]["gains"]) == set(tune_impedance.BOUNDS)
    # the PD's own gains and the ones conf/ carries are always starts: a retune never ends
    # worse than the tuning in use
    from lunar_exp.config import compose

    carried = {k: round(float(v), 4) for k, v in compose([]).controller.items()
               if k in tune_impedance.BOUNDS}
    assert r["budget"]["evaluations"] == 2
    assert {k: v for k, v in r["history"][1].items() if k != "objective"} == carried


def test_make_media_refuses_a_bad_episode_in_one_line(capsys):
    from experiments import make_media

    with pytest.raises(SystemExit) as e:
        make_media.main(["--checkpoint", SHIPPED, "--episode", "-1"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("make_media:") and len(err.splitlines()) == 1


def test_headline_parses_its_options_and_scores_seeds_against_the_targets():
    """experiments/headline.py trains for an hour: here its command line and its checks."""
    from experiments import headline

    with pytest.raises(SystemExit) as e:
        headline.main(["--help"])
    assert e.value.code == 0
    base = {"nominal": {"median_peak_lin": 4.0}, "impedance": {"median_peak_lin": 3.0}}
    good = {"success": 1.0, "lin_within": 0.96, "ang_within": 1.0, "median_peak_lin": 2.2}
    assert all(headline.checks(good, base).values())
    assert not all(headline.checks({**good, "median_peak_lin": 2.3}, base).values())
    assert headline.variant_overrides("default") == []
    assert headline.variant_overrides("paper") == ["reward=paper"]       # the paper's reward table
    assert headline.variant_overrides("end_to_end") == ["variant=end_to_end"]
    assert headline.variant_overrides("no_peak") == ["reward=no_peak"]
