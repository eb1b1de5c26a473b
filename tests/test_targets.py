"""The six-target hit schedule (no simulator)."""

from __future__ import annotations

import pytest
import torch

from badminton_rl.mdp.targets import ScheduleConfig, TargetSchedule
from badminton_rl.shuttle.dataset import TargetDataset


def _schedule(path, n: int, seed: int, dt: float = 0.02) -> TargetSchedule:
    """Six targets, 1 s recovery, a fresh schedule for every world."""
    sch = TargetSchedule(TargetDataset.load(path), n, dt,
                         ScheduleConfig(num_targets=6, recovery_s=1.0), "cpu")
    sch.resample(torch.ones(n, dtype=torch.bool), torch.Generator().manual_seed(seed))
    return sch


def test_targets_advance_six_times_per_episode(small_dataset_path):
    n, dt = 8, 0.02
    sch = _schedule(small_dataset_path, n, seed=0, dt=dt)
    step = torch.zeros(n, dtype=torch.long)
    hits = torch.zeros(n, dtype=torch.long)
    seen_targets = [set() for _ in range(n)]
    while not sch.done(step).all():
        step = step + (~sch.done(step)).long()
        st = sch.state(step)
        assert (st.time_to_hit[~st.hit_now] != 0).all()
        hits += st.hit_now.long()
        for i in range(n):
            seen_targets[i].add(int(sch.idx[i, sch.active[i]]))
        sch.advance(st.hit_now)
    assert hits.tolist() == [6] * n
    assert (sch.active == 5).all()
    # lead time between instants equals the dataset's rounded interception times
    lead = torch.diff(sch.hit_step, dim=1)
    assert torch.equal(lead, sch.flight_steps[sch.idx[:, 1:]])
    assert (lead >= int(0.8 / dt) - 1).all()
    assert torch.equal(sch.end_step, sch.hit_step[:, -1] + 50)


def test_resample_only_masked(small_dataset_path):
    ds = TargetDataset.load(small_dataset_path)
    sch = TargetSchedule(ds, 4, 0.02, ScheduleConfig(), "cpu")
    g = torch.Generator().manual_seed(1)
    sch.resample(torch.ones(4, dtype=torch.bool), g)
    before = sch.idx.clone()
    sch.resample(torch.tensor([False, True, False, False]), g)
    assert torch.equal(sch.idx[[0, 2, 3]], before[[0, 2, 3]])
    assert not torch.equal(sch.idx[1], before[1])


def test_target_state_matches_dataset(small_dataset_path):
    ds = TargetDataset.load(small_dataset_path)
    sch = TargetSchedule(ds, 3, 0.02, ScheduleConfig(), "cpu")
    sch.resample(torch.ones(3, dtype=torch.bool), torch.Generator().manual_seed(2))
    st = sch.state(torch.zeros(3, dtype=torch.long))
    k0 = sch.idx[:, 0]
    assert torch.equal(st.pos_w, ds.hit_pos[k0])
    assert torch.equal(st.quat_w, ds.hit_quat[k0])
    assert torch.equal(st.targets_left, torch.full((3,), 6))
    assert torch.allclose(st.time_to_hit, sch.hit_step[:, 0].float() * 0.02)


def test_time_since_hit_counts_from_the_previous_instant(small_dataset_path):
    from badminton_rl.mdp.state import NO_PREVIOUS_HIT_S

    n, dt = 4, 0.02
    sch = _schedule(small_dataset_path, n, seed=1, dt=dt)
    step = torch.zeros(n, dtype=torch.long)
    first = sch.hit_step[:, 0].clone()
    for _ in range(int(first.max()) + 3):
        step += 1
        st = sch.state(step)
        before_first = step <= first
        assert (st.time_since_hit[before_first] == NO_PREVIOUS_HIT_S).all()
        after = ~before_first
        expect = (step - first).float() * dt
        torch.testing.assert_close(st.time_since_hit[after], expect[after])
        sch.advance(st.hit_now)


def test_skip_ahead_starts_at_a_later_target_with_the_same_spacing(small_dataset_path):
    """skip_ahead (the random first-episode phase): world i starts at target first[i], which
    launches at step 0 and is hit after its own flight time; the later instants keep their
    spacing, the episode still ends recovery_s after the last one, and the targets advance
    normally to the end (K - first hits)."""
    n, K = 6, 6
    sch = _schedule(small_dataset_path, n, seed=3)
    before_hit, before_end = sch.hit_step.clone(), sch.end_step.clone()
    first = torch.arange(n)  # 0 .. 5: unchanged .. only the last target left
    sch.skip_ahead(first)
    assert torch.equal(sch.active, first)
    assert torch.equal(sch.hit_step[0], before_hit[0]) and sch.end_step[0] == before_end[0]
    for i in range(1, n):
        k = int(first[i])
        assert sch.launch_step[i, k] == 0
        assert sch.hit_step[i, k] == sch.flight_steps[sch.idx[i, k]]
        assert torch.equal(torch.diff(sch.hit_step[i, k:]), torch.diff(before_hit[i, k:]))
        assert sch.end_step[i] == sch.hit_step[i, -1] + 50
    step = torch.zeros(n, dtype=torch.long)
    st = sch.state(step)
    assert torch.equal(st.targets_left, K - first)
    assert (st.time_to_hit > 0).all()
    assert torch.equal(st.time_since_hit[1:], torch.zeros(n - 1))  # the previous "instant": step 0
    hits = torch.zeros(n, dtype=torch.long)
    while not sch.done(step).all():
        step = step + (~sch.done(step)).long()
        st = sch.state(step)
        hits += st.hit_now.long()
        sch.advance(st.hit_now)
    assert torch.equal(hits, K - first)


def test_recovery_drawn_per_episode_from_a_range(small_dataset_path):
    n, dt = 512, 0.02
    sch = TargetSchedule(TargetDataset.load(small_dataset_path), n, dt,
                         ScheduleConfig(num_targets=6, recovery_s=(1.0, 2.0)), "cpu")
    sch.resample(torch.ones(n, dtype=torch.bool), torch.Generator().manual_seed(3))
    rec = sch.end_step - sch.hit_step[:, -1]
    assert rec.min() >= 50 and rec.max() <= 100  # on the control grid, both ends included
    assert len(rec.unique()) > 30  # drawn per world, not one value for all
    assert sch.recovery_steps == 100  # the bound the env's episode length is sized by
    # a resample of some worlds redraws only theirs
    keep = sch.end_step.clone()
    mask = torch.zeros(n, dtype=torch.bool)
    mask[:10] = True
    sch.resample(mask, torch.Generator().manual_seed(4))
    assert torch.equal(sch.end_step[10:], keep[10:])


def test_fixed_recovery_draws_nothing(small_dataset_path):
    # a fixed recovery consumes no random numbers: the schedule is what it was before ranges
    ds = TargetDataset.load(small_dataset_path)
    a = TargetSchedule(ds, 16, 0.02, ScheduleConfig(recovery_s=1.0), "cpu")
    a.resample(torch.ones(16, dtype=torch.bool), torch.Generator().manual_seed(5))
    b = TargetSchedule(ds, 16, 0.02, ScheduleConfig(recovery_s=(1.0, 1.0)), "cpu")
    b.resample(torch.ones(16, dtype=torch.bool), torch.Generator().manual_seed(5))
    assert torch.equal(a.idx, b.idx) and torch.equal(a.end_step, b.end_step)
    g = torch.Generator().manual_seed(5)
    torch.randint(0, len(ds), (16, 6), generator=g)
    torch.rand(16, generator=g)
    g2 = torch.Generator().manual_seed(5)
    a.resample(torch.ones(16, dtype=torch.bool), g2)
    assert torch.equal(g.get_state(), g2.get_state())


def test_bad_recovery_is_a_clear_error():
    for bad in ((2.0, 1.0), (-0.1, 1.0), "long", (1.0,)):
        with pytest.raises(ValueError, match="recovery_s"):
            ScheduleConfig(recovery_s=bad).validate()


def _move_speeds(sch: TargetSchedule) -> torch.Tensor:
    """(n, K-1) speed each drawn move asks, computed here from the dataset, not by the schedule."""
    xy = sch.ds.hit_pos[:, :2][sch.idx]  # (n, K, 2)
    moved = (xy[:, 1:] - xy[:, :-1]).norm(dim=-1)
    lead = torch.diff(sch.hit_step, dim=1).float() * sch.dt  # time between the two instants
    return moved / lead


def _drawn(ds, n: int, seed: int, **cfg) -> TargetSchedule:
    sch = TargetSchedule(ds, n, 0.02, ScheduleConfig(recovery_s=1.0, **cfg), "cpu")
    sch.resample(torch.ones(n, dtype=torch.bool), torch.Generator().manual_seed(seed))
    return sch


def test_fast_moves_are_drawn_at_the_share_asked(small_dataset_path):
    ds = TargetDataset.load(small_dataset_path)
    n = 4000
    plain = _drawn(ds, n, seed=7)
    # a threshold that a quarter of the dataset's own moves reach
    thr = float(_move_speeds(plain).flatten().quantile(0.75))
    base = (_move_speeds(plain) >= thr).float().mean()
    assert 0.2 < base < 0.3
    fast = _drawn(ds, n, seed=7, fast_move_share=1.0, fast_move_speed=thr)
    # each favoured move is the first fast one of 8 draws: fast unless all 8 were slow
    assert (_move_speeds(fast) >= thr).float().mean() > 1 - 0.75 ** 8 - 0.03
    half = _drawn(ds, n, seed=7, fast_move_share=0.5, fast_move_speed=thr)
    got = (_move_speeds(half) >= thr).float().mean()
    expect = 0.5 * base + 0.5 * (1 - 0.75 ** 8)
    assert abs(got - expect) < 0.04, (got, expect)
    # the first target has no move before it: it is the uniform draw, as without the option
    assert torch.equal(fast.idx[:, 0], plain.idx[:, 0])
    # the schedule's spacing still follows the targets' own flights
    assert torch.equal(torch.diff(fast.hit_step, dim=1), fast.flight_steps[fast.idx[:, 1:]])
    # the schedule's own measure of a move agrees with the one above
    got_speed = fast.move_speed(fast.idx[:, :-1], fast.idx[:, 1:])
    assert torch.allclose(got_speed, _move_speeds(fast))


def test_no_fast_move_share_draws_nothing_more(small_dataset_path):
    ds = TargetDataset.load(small_dataset_path)
    a = _drawn(ds, 16, seed=8)
    b = _drawn(ds, 16, seed=8, fast_move_share=0.0, fast_move_speed=5.0, fast_move_candidates=3)
    assert torch.equal(a.idx, b.idx) and torch.equal(a.hit_step, b.hit_step)


def test_bad_fast_move_settings_are_clear_errors():
    for key, bad in (("fast_move_share", 1.5), ("fast_move_share", -0.1),
                     ("fast_move_speed", 0.0), ("fast_move_candidates", 0)):
        with pytest.raises(ValueError, match=key):
            ScheduleConfig(**{key: bad}).validate()
