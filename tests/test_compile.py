"""``env.compile=true``: compiled reward terms and hit metrics give the eager results.

Compiling on the CPU takes tens of seconds once (inductor's C++ backend); on a GPU the point is
fewer kernel launches per step (BENCHMARKS.md).
"""

from __future__ import annotations

import torch


def test_compiled_hot_path_matches_eager(make_env):
    envs = [make_env(4, ("stage=s2", f"env.compile={c}")) for c in ("false", "true")]
    g = torch.Generator().manual_seed(0)
    for step in range(6):
        a = 0.3 * torch.randn(4, 21, generator=g)
        outs = [e.step(a) for e in envs]
        (o0, r0, d0, _), (o1, r1, d1, _) = outs
        torch.testing.assert_close(r1, r0, atol=1e-5, rtol=1e-5, msg=f"step {step}")
        assert torch.equal(d0, d1)
        torch.testing.assert_close(o1["policy"], o0["policy"], atol=1e-5, rtol=1e-5)
    # the curriculum sigmas are tensors updated in place (no recompilation per iteration)
    compiled = envs[1]
    sig = compiled._sigmas
    assert set(sig) == {"sigma_p", "sigma_r"}
    compiled._set_sigmas({"sigma_p": 0.5, "sigma_r": 2.0})
    assert sig["sigma_p"].item() == 0.5
    assert compiled.rewards.params["swing"]["sigma_p"] is sig["sigma_p"]
    torch.testing.assert_close(compiled.hitlog.hit_sum, envs[0].hitlog.hit_sum)
