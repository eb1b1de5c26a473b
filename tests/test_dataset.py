"""Training-target dataset: the fast interception against a fine reference, the paper's
statistics, determinism, the stored quaternions and flights, input checks, the file format."""

import pytest
import torch

from badminton_rl.math3d import quat_axis
from badminton_rl.shuttle import dataset as D
from badminton_rl.shuttle.dataset import FORMAT_VERSION, DatasetError, TargetDataset, generate
from badminton_rl.shuttle.dynamics import rk4_step

F64 = torch.float64


@pytest.fixture(scope="module")
def paper_ds() -> TargetDataset:
    return generate(200_000, seed=0, progress=False)


def _reference_crossings(p0, v0, L, z_hit, dt=1e-3, t_max=4.0):
    """Fine fixed-step RK4 (float64); first descending crossing of z*, linear in between."""
    n = p0.shape[0]
    p, v, L, z = p0.double(), v0.double(), L.double(), z_hit.double()
    t_hit = torch.full((n,), float("nan"), dtype=F64)
    p_hit = torch.zeros(n, 3, dtype=F64)
    v_hit = torch.zeros(n, 3, dtype=F64)
    done = (p[:, 2] < z) & (v[:, 2] <= 0)
    for k in range(int(t_max / dt)):
        p1, v1 = rk4_step(p, v, dt, L)
        new = ~done & (p[:, 2] >= z) & (p1[:, 2] < z)
        if new.any():
            f = ((p[new, 2] - z[new]) / (p[new, 2] - p1[new, 2]))[:, None]
            t_hit[new] = (k + f[:, 0]) * dt
            p_hit[new] = p[new] + f * (p1[new] - p[new])
            v_hit[new] = v[new] + f * (v1[new] - v[new])
        done |= (p1[:, 2] < z) & (v1[:, 2] <= 0)
        p, v = p1, v1
        if done.all():
            break
    return t_hit, p_hit, v_hit


def test_fast_interception_matches_fine_reference():
    n = 3000
    p0, v0, L, z_hit = D._sample_launch(n, 7, D.PAPER_RANGES, 3.4, (0.8, 1.2), D.PAPER_BAND, "cpu")
    t_ref, p_ref, v_ref = _reference_crossings(p0, v0, L, z_hit)
    # every crossing (huge box, no time limit)
    big = {"x": (-100.0, 100.0), "y": (-100.0, 100.0)}
    idx, s = D._intercept_chunk(p0, v0, L, z_hit, big, 0.0)
    assert torch.equal(idx, (~t_ref.isnan()).nonzero().squeeze(1)) and len(idx) > 0.9 * n
    pos_err = (s[0:3].T.double() - p_ref[idx]).norm(dim=-1)
    time_err = (s[6].double() - t_ref[idx]).abs()
    vel_err = (s[3:6].T.double() - v_ref[idx]).norm(dim=-1)
    vz, t = v_ref[idx, 2].abs(), t_ref[idx]
    # along the flight the error is tiny everywhere; near an apex (|v_z| small) a height error
    # becomes a large time error, so the acceptance bounds (1 mm, 1 ms) are for steep crossings
    assert (time_err * vz).max() < 1e-4
    steep = vz >= 1.0
    assert pos_err[steep].max() < 1e-3 and time_err[steep].max() < 1e-3
    assert pos_err[steep].max() < 2e-4 and time_err[steep].max() < 5e-5
    # grazing crossings come just after the apex, far too early to be kept
    assert t[~steep].max() < 0.8
    late = t >= 0.8
    assert pos_err[late].max() < 1e-4 and time_err[late].max() < 2e-5
    assert vel_err[late].max() < 2e-4
    # the paper's box and time limit select the same flights as the reference
    box = D.PAPER_BOX
    keep_ref = ((p_ref[:, 0] >= box["x"][0]) & (p_ref[:, 0] <= box["x"][1])
                & (p_ref[:, 1] >= box["y"][0]) & (p_ref[:, 1] <= box["y"][1]) & (t_ref >= 0.8))
    idx_box, s_box = D._intercept_chunk(p0, v0, L, z_hit, box, 0.8)
    assert torch.equal(idx_box, keep_ref.nonzero().squeeze(1))
    ds = generate(n, seed=7, alpha_range=(0.8, 1.2), progress=False, chunk_size=1000)
    assert torch.equal(ds.launch_pos, p0[idx_box]) and torch.equal(ds.L, L[idx_box])
    assert torch.equal(ds.hit_time, s_box[6]) and torch.equal(ds.hit_pos, s_box[0:3].T)


def test_uniform_heights_match_fine_reference():
    n = 1500
    p0, v0, L, z_hit = D._sample_launch(n, 8, D.PAPER_RANGES, 3.4, None, D.PAPER_BAND, "cpu",
                                        "uniform")
    assert z_hit.min() >= 1.5 and z_hit.max() <= 1.6 and z_hit.std() > 0.02
    t_ref, p_ref, _ = _reference_crossings(p0, v0, L, z_hit)
    idx, s = D._intercept_chunk(p0, v0, L, z_hit, D.PAPER_BOX, 0.8)
    keep_ref = ((p_ref[:, 0].abs() <= 0.8) & (p_ref[:, 1] >= -1.0) & (p_ref[:, 1] <= 0.2)
                & (t_ref >= 0.8))
    assert torch.equal(idx, keep_ref.nonzero().squeeze(1))
    assert (s[0:3].T.double() - p_ref[idx]).norm(dim=-1).max() < 1e-4
    assert (s[6].double() - t_ref[idx]).abs().max() < 2e-5


def test_grazing_apex_inside_one_step_is_found():
    """A flight climbing from below z* whose apex only just tops z* within a single step."""
    p0 = torch.tensor([[2.0, 0.0, 1.0]])
    vz = torch.linspace(3.2, 3.8, 61)
    p0, v0 = p0.expand(61, 3).clone(), torch.stack((torch.full_like(vz, -1.0), 0 * vz, vz), 1)
    L, z_hit = torch.full((61,), 3.4), torch.full((61,), 1.5)
    t_ref, _, _ = _reference_crossings(p0, v0, L, z_hit, dt=1e-4, t_max=1.5)
    idx, s = D._intercept_chunk(p0, v0, L, z_hit, {"x": (-9.0, 9.0), "y": (-9.0, 9.0)}, 0.0)
    found_ref = (~t_ref.isnan()).nonzero().squeeze(1)
    assert 0 < len(found_ref) < 61 and torch.equal(idx, found_ref)
    assert (s[6].double() - t_ref[idx]).abs().max() < 1e-3


def test_refine_finds_an_apex_inside_one_step():
    """Both ends of a 50 ms step below z* = 1.5 m, the apex between them above (or not)."""
    zh = 1.5
    s0 = torch.zeros(7, 2, dtype=F64)
    s0[0], s0[2], s0[3] = 1.0, zh - 0.0005, -2.0
    s0[5] = torch.tensor([0.13, 0.05], dtype=F64)  # apex ~0.36 mm above z*, ~0.37 mm below
    nil = torch.full((2,), -1.0 / 3.4, dtype=F64)
    rk = D._RK4(2, "cpu", F64)
    s1 = torch.empty_like(s0)
    h = rk.step(s0, s1, nil, 0.05).clone()
    assert (s1[2] < zh).all() and (s1[5] < 0).all()
    ev = torch.cat((s0, h[None], s1[2:3], s1[5:6], nil[None], torch.full((1, 2), zh, dtype=F64)))
    valid, s = D._refine(ev, rk)
    assert valid.tolist() == [True, False]
    t_ref, p_ref, _ = _reference_crossings(s0[:3, :1].T, s0[3:6, :1].T, torch.full((1,), 3.4),
                                           torch.full((1,), zh), dt=1e-5, t_max=0.05)
    assert abs(s[2, 0].item() - zh) < 1e-9 and s[5, 0] < 0
    assert abs(s[6, 0].item() - t_ref[0].item()) < 1e-6
    assert (s[0:3, 0] - p_ref[0]).norm() < 1e-6


def test_generator_is_deterministic():
    kw = {"n_raw": 40_000, "alpha_range": (0.8, 1.2), "progress": False}
    a = generate(seed=5, **kw)
    b = generate(seed=5, chunk_size=7_777, workers=2, **kw)
    c = generate(seed=5, chunk_size=40_000, workers=1, **kw)
    for name, t in a.tensors().items():
        assert torch.equal(t, b.tensors()[name]) and torch.equal(t, c.tensors()[name]), name
    other = generate(seed=6, **kw)
    assert not torch.equal(a.launch_pos[:100], other.launch_pos[:100])


def test_paper_statistics(paper_ds):
    ds, n_raw = paper_ds, 200_000
    frac = len(ds) / n_raw
    assert 0.08 <= frac <= 0.14
    t = ds.hit_time
    assert ((t >= 0.8) & (t <= 1.4)).float().mean() >= 0.70
    assert t.min() >= 0.8
    x, y, z = ds.hit_pos.unbind(-1)
    assert ((x >= -0.8) & (x <= 0.8) & (y >= -1.0) & (y <= 0.2)).all()
    assert (z - 1.6).abs().max() < 1e-5  # entering the band [1.5, 1.6] from above
    assert (ds.hit_vel[:, 2] < 0).all()  # descending
    assert ds.meta["raw_count"] == n_raw and ds.meta["kept_count"] == len(ds)
    assert ds.meta["format_version"] == FORMAT_VERSION and ds.meta["seed"] == 0
    assert torch.equal(ds.L, torch.full_like(ds.L, 3.4))
    for name, tensor in ds.tensors().items():
        assert tensor.shape[0] == len(ds), name
        if name != "flight_len":
            assert tensor.dtype == torch.float32 and torch.isfinite(tensor).all(), name


def test_quaternions_are_unit_and_point_z_against_the_flight(paper_ds):
    q, v = paper_ds.hit_quat.double(), paper_ds.hit_vel.double()
    assert torch.allclose(q.norm(dim=-1), torch.ones(len(q), dtype=F64), atol=1e-6)
    n_star = -v / v.norm(dim=-1, keepdim=True)
    assert (quat_axis(q, 2) - n_star).norm(dim=-1).max() < 1e-5
    # the project-wide convention (math3d.quat_from_z_axis): local y as close to world +y as
    # possible, i.e. world +y with its part along z removed
    e_y = torch.tensor([0.0, 1.0, 0.0], dtype=F64).expand_as(n_star)
    y_want = e_y - n_star[:, 1:2] * n_star
    y_want = y_want / y_want.norm(dim=-1, keepdim=True)
    assert (quat_axis(q, 1) - y_want).norm(dim=-1).max() < 1e-5


def test_flight_samples(paper_ds):
    ds = paper_ds.subset(torch.arange(0, len(paper_ds), 50))
    n, T = ds.flight_pos.shape[:2]
    t, k = ds.hit_time.double(), ds.flight_len
    assert ((k - 1) * D.SAMPLE_DT <= t).all() and (k * D.SAMPLE_DT > t).all()
    assert T == int(paper_ds.flight_len.max())
    assert torch.equal(ds.flight_pos[:, 0], ds.launch_pos)
    # fine reference at the sample times
    p, v, L = ds.launch_pos.double(), ds.launch_vel.double(), ds.L.double()
    ref = torch.empty(n, T, 3, dtype=F64)
    ref[:, 0] = p
    for j in range(1, T):
        for _ in range(10):
            p, v = rk4_step(p, v, D.SAMPLE_DT / 10, L)
        ref[:, j] = p
    valid = torch.arange(T)[None] < k[:, None]
    assert (ds.flight_pos.double() - ref).norm(dim=-1)[valid].max() < 1e-3
    last = ds.flight_pos[torch.arange(n), k - 1]
    assert torch.equal(ds.flight_pos[~valid], last[:, None].expand(n, T, 3)[~valid])
    # the last valid sample is less than one 20 ms step before the interception
    assert ((last - ds.hit_pos).norm(dim=-1) < 0.02 * ds.hit_vel.norm(dim=-1) + 1e-4).all()


def test_uniform_hit_height_spreads_targets_over_the_band():
    entry = generate(50_000, seed=2, progress=False)
    uni = generate(50_000, seed=2, hit_height="uniform", progress=False)
    z = uni.hit_pos[:, 2]
    assert z.min() >= 1.5 - 1e-5 and z.max() <= 1.6 + 1e-5 and 0.02 < z.std() < 0.035
    assert abs(len(uni) / len(entry) - 1) < 0.05  # the rule hardly changes what is kept
    assert uni.meta["hit_height"] == "uniform" and entry.meta["hit_height"] == "entry"


def test_nothing_kept_is_a_valid_dataset(tmp_path):
    ds = generate(5_000, box={"x": (50.0, 60.0)}, progress=False)
    assert len(ds) == 0 and ds.flight_pos.shape == (0, 1, 3) and ds.meta["kept_count"] == 0
    ds.save(tmp_path / "empty.pt")
    assert len(TargetDataset.load(tmp_path / "empty.pt")) == 0


def test_alpha_range_scales_length():
    ds = generate(40_000, seed=1, L=3.0, alpha_range=(0.8, 1.2), progress=False)
    assert ds.L.min() >= 2.4 - 1e-6 and ds.L.max() <= 3.6 + 1e-6 and ds.L.std() > 0.1
    assert ds.meta["alpha_range"] == [0.8, 1.2] and ds.meta["L"] == 3.0


@pytest.mark.parametrize("kwargs, match", [
    ({"n_raw": 0}, "n_raw"),
    ({"n_raw": -5}, "n_raw"),
    ({"L": 0.0}, "L must be > 0"),
    ({"L": -3.4}, "L must be > 0"),
    ({"ranges": {"vx": (-13.0, -25.0)}}, r"ranges\['vx'\].*low <= high"),
    ({"ranges": {"speed": (1.0, 2.0)}}, "unknown ranges keys"),
    ({"box": {"x": (0.8, -0.8)}}, r"box\['x'\].*low <= high"),
    ({"band": (1.6, 1.5)}, "band.*low <= high"),
    ({"alpha_range": (1.2, 0.8)}, "alpha_range.*low <= high"),
    ({"alpha_range": (0.0, 1.2)}, "alpha_range.*> 0"),
    ({"ranges": {"px": (5.0,)}}, "pair"),
    ({"min_time": -1.0}, "min_time"),
    ({"hit_height": "middle"}, "hit_height"),
])
def test_bad_inputs_fail_clearly(kwargs, match):
    args = {"n_raw": 100, "progress": False} | kwargs
    with pytest.raises(ValueError, match=match):
        generate(**args)


def test_save_load_round_trip(paper_ds, tmp_path):
    ds = paper_ds.subset(slice(0, 500))
    path = tmp_path / "sub" / "targets.pt"
    ds.save(path)
    assert [p.name for p in path.parent.iterdir()] == ["targets.pt"]  # no temp file left
    back = TargetDataset.load(path)
    assert len(back) == 500 and back.meta == ds.meta
    for name, t in ds.tensors().items():
        assert torch.equal(back.tensors()[name], t), name
    ds.save(path)  # overwrite in place
    assert len(TargetDataset.load(path, device="cpu")) == 500


def test_subset_and_to(paper_ds):
    mask = paper_ds.hit_time > 1.2
    sub = paper_ds.subset(mask)
    assert len(sub) == int(mask.sum()) and (sub.hit_time > 1.2).all()
    assert sub.flight_pos.shape[1:] == paper_ds.flight_pos.shape[1:]
    moved = sub.to("cpu")
    assert torch.equal(moved.hit_pos, sub.hit_pos) and moved.meta is sub.meta


def test_load_errors_are_clear(paper_ds, tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        TargetDataset.load(tmp_path / "nope.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"this is not a torch file")
    with pytest.raises(DatasetError, match="cannot read target dataset"):
        TargetDataset.load(junk)
    good = tmp_path / "good.pt"
    paper_ds.subset(slice(0, 10)).save(good)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(DatasetError, match="cannot read target dataset"):
        TargetDataset.load(truncated)
    payload = torch.load(good, weights_only=True)
    payload["format_version"] = FORMAT_VERSION + 1
    torch.save(payload, tmp_path / "v2.pt")
    with pytest.raises(DatasetError, match=f"version {FORMAT_VERSION + 1}.*version {FORMAT_VERSION}"):
        TargetDataset.load(tmp_path / "v2.pt")
    payload["format_version"] = FORMAT_VERSION
    del payload["tensors"]["hit_quat"], payload["tensors"]["flight_len"]
    torch.save(payload, tmp_path / "partial.pt")
    with pytest.raises(DatasetError, match="hit_quat, flight_len"):
        TargetDataset.load(tmp_path / "partial.pt")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(DatasetError, match="not a badminton_rl target dataset"):
        TargetDataset.load(tmp_path / "other.pt")
