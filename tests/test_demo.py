"""make demo: which conditions a shipped policy is played under."""

import json

from badminton_rl.demo import policy_stage


def test_policy_stage_reads_the_last_training_stage(tmp_path):
    policy = tmp_path / "policy.pt"
    assert policy_stage(policy) == "s3"  # no metadata: the acceptance conditions
    meta = tmp_path / "metadata.json"
    meta.write_text(json.dumps({"stages": [{"stage": "s1"}, {"stage": "s2"}]}))
    assert policy_stage(policy) == "s2"
    meta.write_text(json.dumps({"stages": []}))
    assert policy_stage(policy, default="s1") == "s1"
