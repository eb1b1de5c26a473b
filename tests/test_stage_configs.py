"""Every stage config composes with Hydra and lists exactly the terms and weights of Table V
(plus our additions: S2's dense ``racket_approach`` and ``hit_stance``, which S3 drops with the
other shaping, and the cost per fall ``termination``, which S3 keeps)."""

import warnings
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from badminton_rl.mdp.state import MdpState
from badminton_rl.rewards import RewardManager, SigmaCurriculum

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
TEST_CONF = Path(__file__).resolve().parent / "conf_stage_only"

S1 = {
    "base_height": 5, "base_ang_vel_xy": -10, "base_orientation": -50, "contact_no_vel": -10,
    "feet_orientation": 10, "feet_no_fly": -2, "feet_height": 10, "feet_distance": 2,
    "air_land_time": -500, "sym_contact_forces": 1, "sym_step": -5, "face_the_net": 8,
    "target_approach": 30,
    "action_rate": -0.8, "dof_pos_limit": -30, "dof_vel_limit": -0.1, "dof_torque_limit": -0.1,
    "dof_acc": -5e-5, "dof_vel": -1e-3, "dof_torque": -1e-4, "momentum_positive": 5,
}
S2 = {**S1, "face_the_net": 5, "target_approach": 15, "swing": 4000, "y_align": 5, "hold": 10,
      "energy": -0.01, "collision": -10, "racket_approach": 100, "termination": -10000,
      "hit_stance": 150}
S3 = {k: v for k, v in S2.items()
      if k not in ("feet_height", "feet_distance", "sym_contact_forces", "sym_step",
                   "target_approach", "racket_approach", "hit_stance")}
S3["dof_torque_limit"] = -0.5
S3["hit_speed"] = 4000.0  # ours, on in S3 since session 39
S3_APPROACH = {**S3, "target_approach": 15, "racket_approach": 100}  # S3 run 10's H

TIGHT = {"sigma_p": 0.1, "sigma_r": 1.0, "sigma_v": 3.0}
LOOSE = {"sigma_p": 2.0, "sigma_r": 8.0, "sigma_v": 3.0}

# stage: (weights, previous, domain_rand/obs_noise, has curriculum, swing sigmas)
EXPECTED = {
    "s1": (S1, None, False, False, None),
    "s2": (S2, "s1", False, True, LOOSE),
    "s3": (S3, "s2", True, False, TIGHT),
    "s3_after_s1": (S3, "s1", True, False, TIGHT),
    "s2_scratch": (S2, None, False, True, LOOSE),
    "s12_only": (S2, "s2", False, False, TIGHT),
    "s3_approach": (S3_APPROACH, "s2", True, False, TIGHT),
    "s3_approach_tightening": (S3_APPROACH, "s2", True, True, TIGHT),
}
# the curricula's (sigma_p, sigma_r) ends: S2's, and the 18-level one of S2 runs 4-5
CURRICULUM_ENDS = {"s3_approach_tightening": ((2.0, 0.009103), (8.0, 0.18946))}


@pytest.fixture(scope="module")
def stages():
    """Each stage composed the way training composes it: a primary config whose defaults pick
    ``stage: s1``, overridden on the command line with ``stage=<name>``."""
    out = {}
    with initialize_config_dir(config_dir=str(TEST_CONF), version_base="1.3"):
        for name in EXPECTED:
            cfg = compose("stage_only", overrides=[f"hydra.searchpath=[file://{CONF}]",
                                                   f"stage={name}"])
            out[name] = cfg.stage
    return out


@pytest.mark.parametrize("name", list(EXPECTED))
def test_stage_lists_exactly_table_v(stages, name):
    weights, previous, rand, has_curriculum, sigmas = EXPECTED[name]
    stage = stages[name]
    assert stage.name == name
    assert stage.previous == previous
    assert stage.domain_rand is rand and stage.obs_noise is rand
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no weight-sign mismatch in any stage
        m = RewardManager(stage.rewards, 2, "cpu", 0.02)
    assert m.weights == pytest.approx(weights)
    assert sorted(m.term_names) == sorted(weights)
    if sigmas is not None:
        assert m.params["swing"] == pytest.approx(sigmas)
    curriculum = SigmaCurriculum.from_stage(stage)
    assert (curriculum is not None) is has_curriculum
    if curriculum is not None:
        ends = CURRICULUM_ENDS.get(name, ((2.0, 0.1), (8.0, 1.0)))
        assert (curriculum.cfg.sigma_p, curriculum.cfg.sigma_r) == ends
        m.set_params(curriculum.term, **curriculum.update(0))
    total = m.compute(MdpState.zeros(2))
    assert total.shape == (2,)


def test_s3_approach_keeps_s2s_parameters(stages):
    """The two terms s3_approach restores carry S2's parameters, not defaults of their own."""
    for term in ("target_approach", "racket_approach"):
        assert stages["s3_approach"].rewards[term].params == stages["s2"].rewards[term].params
    assert stages["s3_approach"].rewards.hit_speed == stages["s3"].rewards.hit_speed


def test_stages_are_deltas_not_copies():
    """s2 and s3 restate only what changes; the parameters live once, in the stage adding a term."""
    s1 = OmegaConf.load(CONF / "stage" / "s1.yaml")
    for later in ("s2", "s3"):
        raw = OmegaConf.load(CONF / "stage" / f"{later}.yaml")
        assert raw.defaults[0] == {"s2": "s1", "s3": "s2"}[later]
        for term, entry in raw.rewards.items():
            if term in s1.rewards and "params" in entry:
                assert term == "swing" or entry.params != s1.rewards[term].get("params")


def test_every_param_is_written_in_conf(stages):
    """Term parameters live in conf/: each active term states every parameter it has."""
    m = RewardManager(stages["s2"].rewards, 1, "cpu", 0.02)
    for name in m.term_names:
        given = dict(stages["s2"].rewards[name].get("params") or {})
        assert set(given) == set(m.spec(name).params), name


def test_stage_group_selected_directly():
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(overrides=["+stage=s3"])
    assert "target_approach" in cfg.stage.rewards  # still there, with weight null
    assert cfg.stage.rewards.target_approach.weight is None


def test_list_terms_prints_the_table(capsys, load_tool):
    tool = load_tool("list_terms")
    assert tool.main(["stage=s3"]) == 0
    out = capsys.readouterr().out
    assert "stage s3: 23 terms" in out
    lines = out.splitlines()
    body = lines[next(i for i, line in enumerate(lines) if line.startswith("---")) + 1:]
    rows = {line.split()[0]: line.split() for line in body if line.strip()}
    assert set(rows) == set(S3)
    assert rows["dof_torque_limit"][3:5] == ["-0.5", "-0.01"]  # weight, weight*dt
    assert "sigma_p=0.1" in " ".join(rows["swing"])
    assert "target_approach" not in out  # dropped terms are not listed
