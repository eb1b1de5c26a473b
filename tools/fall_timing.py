"""When in an episode a policy falls: after how many of the six instants, and how far from the
last instant passed and from the episode's end.

    python tools/fall_timing.py --policy policies/target_known/policy.pt --worlds 64 --steps 900

A diagnostic for a falls-per-episode curve that rises while the episode length does not: a
policy that falls only after its sixth instant (in the second of recovery before the time-out)
loses almost no reward by it, and the episode is nearly as long as one without a fall. Stage
s2's conditions by default; held-out targets (seed 1). Prints a table of the falls by instants
passed, and JSON with every fall's numbers.
"""

from __future__ import annotations

import json

import torch


def fall_phase(step: torch.Tensor, hit_steps: torch.Tensor, end_step: torch.Tensor
               ) -> dict[str, torch.Tensor]:
    """Where in its schedule an episode fell: for worlds that fell at episode step ``step``
    (M,) with scheduled instants ``hit_steps`` (M, K) and time-out step ``end_step`` (M,):
    ``passed`` (M,) instants at or before the fall, ``since_last`` (M,) steps since the last
    instant passed (-1 when none had), ``to_end`` (M,) steps the episode still had."""
    passed_mask = hit_steps <= step.unsqueeze(-1)
    passed = passed_mask.sum(-1)
    last = torch.where(passed_mask, hit_steps, torch.full_like(hit_steps, -1)).amax(-1)
    since_last = torch.where(passed > 0, step - last, torch.full_like(step, -1))
    return {"passed": passed, "since_last": since_last, "to_end": end_step - step}


def table(passed: torch.Tensor, k: int) -> list[dict]:
    """Falls per number of instants passed, 0..k."""
    n = max(int(passed.numel()), 1)
    return [{"instants_passed": i, "falls": int((passed == i).sum()),
             "share": float((passed == i).sum()) / n} for i in range(k + 1)]


def main(argv: list[str] | None = None) -> dict:
    from badminton_rl.eval import study_env_and_policy, study_parser

    ap = study_parser(__doc__.splitlines()[0], worlds=64)
    ap.add_argument("--steps", type=int, default=900)
    ap.add_argument("--out", default=None, help="write the JSON here too")
    a = ap.parse_args(argv)
    env, policy = study_env_and_policy(a)
    sched = env.schedule
    obs = env.get_observations()
    rows: dict[str, list[torch.Tensor]] = {"passed": [], "since_last": [], "to_end": []}
    episodes = 0
    with torch.inference_mode():
        for t in range(a.steps):
            step = env.episode_length_buf + 1
            hits, end = sched.hit_step.clone(), sched.end_step.clone()
            obs, _, dones, _ = env.step(policy(obs["policy"]))
            episodes += int(dones.sum())
            fell = env.last_fell
            if fell.any():
                ph = fall_phase(step[fell], hits[fell], end[fell])
                for key, v in ph.items():
                    rows[key].append(v.cpu())
            if (t + 1) % 250 == 0:
                print(f"  [fall_timing] step {t + 1}: {episodes} episodes, "
                      f"{sum(len(r) for r in rows['passed'])} falls", flush=True)
    cat = {k: (torch.cat(v) if v else torch.zeros(0, dtype=torch.long)) for k, v in rows.items()}
    k = int(sched.k_max)
    dt = env.dt
    after_last = cat["passed"] == k
    report = {
        "policy": a.policy, "stage": a.stage, "worlds": a.worlds, "steps": a.steps,
        "episodes_ended": episodes, "falls": int(cat["passed"].numel()),
        "by_instants_passed": table(cat["passed"], k),
        "after_last_instant_s": (cat["since_last"][after_last].float() * dt).tolist(),
        "to_end_s": (cat["to_end"].float() * dt).tolist(),
    }
    print(f"{report['falls']} falls in {episodes} ended episodes ({a.worlds} worlds x {a.steps} "
          f"steps, stage {a.stage} conditions)")
    for r in report["by_instants_passed"]:
        print(f"  after {r['instants_passed']} instants: {r['falls']:4d}  ({r['share']:.0%})")
    if after_last.any():
        s = cat["since_last"][after_last].float() * dt
        e = cat["to_end"][after_last].float() * dt
        lo, hi = (x * dt for x in sched.recovery_steps_range)
        span = f"{lo:.2f} s" if lo == hi else f"{lo:.2f}-{hi:.2f} s (drawn per episode)"
        print(f"  falls after the last instant: {s.mean():.2f} s after it on average "
              f"(min {s.min():.2f}, max {s.max():.2f}), {e.mean():.2f} s before the time-out "
              f"(min {e.min():.2f}); the recovery lasts {span}")
    print(json.dumps(report))
    if a.out:
        with open(a.out, "w") as f:
            json.dump(report, f, indent=1)
    return report


if __name__ == "__main__":
    main()
