"""S3 keeps the swing sigmas where S2's curriculum left them (``inherit_sigmas: true``)."""

import pytest

from badminton_rl.cfgutil import ConfigError
from badminton_rl.envs.stage import inherited_sigmas
from badminton_rl.rewards import SigmaCurriculum

CUR = {"term": "swing", "mode": "error", "schedule": "geometric", "sigma_p": [2.0, 0.009103],
       "sigma_r": [8.0, 0.18946], "num_levels": 18, "patience": 20, "error_ratio": 0.5}


def _s2_state(level: int) -> dict:
    c = SigmaCurriculum(CUR)
    c.level, c.progress = level, level / 18
    return {"iteration": 4153, "curriculum": c.state_dict()}


def test_sigmas_come_from_the_curriculum_state():
    term, sig = inherited_sigmas(_s2_state(12))
    assert term == "swing"
    # level 12 of 18 on the geometric schedule: 2.0 * (0.009103 / 2.0) ** (12 / 18)
    assert sig["sigma_p"] == pytest.approx(2.0 * (0.009103 / 2.0) ** (12 / 18))
    assert sig["sigma_r"] == pytest.approx(8.0 * (0.18946 / 8.0) ** (12 / 18))
    assert sig["sigma_p"] == pytest.approx(0.0549, abs=5e-4)  # run 4's last value


def test_a_saved_inheritance_wins_and_nothing_gives_none():
    state = {"curriculum": None,
             "inherited_sigmas": {"term": "swing", "sigma_p": 0.05, "sigma_r": 0.6}}
    assert inherited_sigmas(state) == ("swing", {"sigma_p": 0.05, "sigma_r": 0.6})
    assert inherited_sigmas({"iteration": 388, "curriculum": None}) is None  # an S1 checkpoint
    assert inherited_sigmas(None) is None


def test_s3_env_takes_s2s_last_sigmas_and_keeps_them_across_chunks(make_env):
    s2 = make_env(overrides=("stage=s2", "stage.curriculum.num_levels=18",
                             "stage.curriculum.sigma_p=[2.0,0.009103]",
                             "stage.curriculum.sigma_r=[8.0,0.18946]"))
    s2.curriculum.level, s2.curriculum.progress = 12, 12 / 18
    state = s2.state_dict()
    want = s2.curriculum.sigmas()
    s3 = make_env(overrides=("stage=s3",))
    assert s3.rewards.params["swing"]["sigma_p"] == pytest.approx(0.1)  # the config's value
    s3.load_state_dict(state)
    got = s3.rewards.params["swing"]
    assert got["sigma_p"] == pytest.approx(want["sigma_p"]) and got["sigma_p"] < 0.06
    assert got["sigma_r"] == pytest.approx(want["sigma_r"])
    # the next S3 chunk resumes an S3 checkpoint, which has no curriculum: it keeps them
    again = make_env(overrides=("stage=s3",))
    again.load_state_dict(s3.state_dict())
    assert again.rewards.params["swing"]["sigma_p"] == pytest.approx(want["sigma_p"])
    # without the flag the stage's own params hold; after S1 (no curriculum) too
    fixed = make_env(overrides=("stage=s3", "stage.inherit_sigmas=false"))
    fixed.load_state_dict(state)
    assert fixed.rewards.params["swing"]["sigma_p"] == pytest.approx(0.1)
    after_s1 = make_env(overrides=("stage=s3",))
    after_s1.load_state_dict({"iteration": 388, "curriculum": None})
    assert after_s1.rewards.params["swing"]["sigma_p"] == pytest.approx(0.1)


def test_s3_with_the_curriculum_continues_s2s_level_and_tightens_on(make_env):
    """s3_approach_tightening: an S2 checkpoint's curriculum level carries over (no frozen
    inheritance), and the level keeps moving with the errors in S3."""
    s2 = make_env(overrides=("stage=s2_scratch", "stage.curriculum.num_levels=18",
                             "stage.curriculum.sigma_p=[2.0,0.009103]",
                             "stage.curriculum.sigma_r=[8.0,0.18946]"))
    s2.curriculum.level, s2.curriculum.progress = 8, 8 / 18
    want = s2.curriculum.sigmas()
    s3 = make_env(overrides=("stage=s3_approach_tightening",))
    s3.load_state_dict(s2.state_dict())
    assert s3.curriculum.level == 8 and s3.inherited_sigmas is None
    assert s3.rewards.params["swing"]["sigma_p"] == pytest.approx(want["sigma_p"])
    # errors far inside the level's kernel move it on, as in S2 (error mode)
    for it in (s3.iteration, s3.iteration + 100):  # the first sets its origin; patience 20
        s3.curriculum.update(it, pos_err=0.01, ori_err=0.05)
    assert s3.curriculum.level > 8
    # its own checkpoint resumes the same way (the next window)
    again = make_env(overrides=("stage=s3_approach_tightening",))
    again.load_state_dict(s3.state_dict())
    assert again.curriculum.level == s3.curriculum.level


def test_the_curriculum_starts_near_the_sigmas_of_a_checkpoint_without_one(make_env, capsys):
    """s3_approach_tightening resumed from a plain S3 checkpoint (which holds the sigmas it
    inherited, no curriculum state) starts at the nearest level, not at the loose end."""
    s3 = make_env(overrides=("stage=s3",))
    s3.load_state_dict(_s2_state(12))  # S3 holds level 12's sigmas
    tight = make_env(overrides=("stage=s3_approach_tightening",))
    assert tight.rewards.params["swing"]["sigma_p"] == pytest.approx(2.0)  # before the resume
    tight.load_state_dict(s3.state_dict())
    assert tight.curriculum.level == 12
    assert "starts at level 12 of 18" in capsys.readouterr().out
    assert tight.rewards.params["swing"]["sigma_p"] == pytest.approx(
        s3.rewards.params["swing"]["sigma_p"])
    # an S1 checkpoint (nothing to inherit) leaves the curriculum at its loose start
    after_s1 = make_env(overrides=("stage=s3_approach_tightening",))
    after_s1.load_state_dict({"iteration": 388, "curriculum": None})
    assert after_s1.curriculum.level == 0
    # an iteration-mode curriculum cannot be placed by sigmas: it says so and starts loose
    clock = make_env(overrides=("stage=s3_approach_tightening",
                                "stage.curriculum.mode=iteration"))
    capsys.readouterr()
    clock.load_state_dict(s3.state_dict())
    assert "starts at its loose end" in capsys.readouterr().out
    assert clock.rewards.params["swing"]["sigma_p"] == pytest.approx(2.0)


def test_start_near_picks_the_nearest_level_in_log_space():
    c = SigmaCurriculum(CUR)
    assert c.start_near(2.0 * (0.009103 / 2.0) ** (5 / 18) * 1.1) == 5
    assert c.start_near(100.0) == 0 and c.start_near(1e-6) == 18
    assert c.progress == 1.0
    with pytest.raises(ConfigError, match="iteration-mode"):
        SigmaCurriculum({**CUR, "mode": "iteration"}).start_near(0.1)
