"""tools/plot_curves.py: chunks joined by step, and branched runs overlaid with --run."""

import gzip
from pathlib import Path

import pytest
from torch.utils.tensorboard import SummaryWriter


def _events(path, tag, steps):
    w = SummaryWriter(str(path))
    for s in steps:
        w.add_scalar(tag, float(s), s)
    w.close()
    return str(path)


def test_read_scalars_joins_resumed_chunks_by_step(load_tool, tmp_path):
    pc = load_tool("plot_curves")
    a = _events(tmp_path / "a", "Hit/success_rate", [1, 2])
    b = _events(tmp_path / "b", "Hit/success_rate", [3, 4])
    assert [s for s, _ in pc.read_scalars([a, b], ["Hit/success_rate"])["Hit/success_rate"]] == \
        [1, 2, 3, 4]


def test_run_groups_draw_one_figure_and_bad_arguments_are_clear(load_tool, tmp_path, capsys):
    pc = load_tool("plot_curves")
    a = _events(tmp_path / "a", "Hit/pos_err", [1, 2])
    b1 = _events(tmp_path / "b1", "Hit/pos_err", [1, 2])
    b2 = _events(tmp_path / "b2", "Hit/pos_err", [3])
    out = tmp_path / "fig.png"
    pc.main(["--run", "A", a, "--run", "B", b1, b2, "--tags", "Hit/pos_err", "--out", str(out)])
    assert out.stat().st_size > 0 and "Hit/pos_err" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="not both"):
        pc.main([a, "--run", "B", b1, "--out", str(out)])
    with pytest.raises(SystemExit, match="a label and at least one folder"):
        pc.main(["--run", "B", "--out", str(out)])
    with pytest.raises(SystemExit, match="none of the tags"):
        pc.main(["--run", "A", a, "--tags", "Nope/tag", "--out", str(out)])


def _block(it: int, pos_err: float) -> str:
    """One iteration as rsl-rl 5.5.1 prints it (lines from a session-52 log, values changed)."""
    return (f"\x1b[1m{f' Learning iteration {it}/101440 ':^80}\x1b[0m \n\n"
            "                               Run name: s2_scratch\n"
            "                            Total steps: 310444032 \n"
            "                       Steps per second: 207049 \n"
            "                        Collection time: 0.434s \n"
            "                        Mean value loss: 94.7392\n"
            "                            Mean reward: 601.19\n"
            "                    Mean episode length: 447.36\n"
            "                        Mean action std: 0.69\n"
            f"                            Hit/pos_err: {pos_err:.4f}\n"
            "              Episode/falls_per_episode: 0.0359\n"
            "Episode/falls_after_last_instant_per_episode: 0.0000\n"
            "                     Mean episode jumps: 2.0000\n"
            "                           Time elapsed: 0:25:58\n")


def test_a_training_log_is_read_under_the_event_files_tags(load_tool, tmp_path):
    """When the events were lost, the printed log stands in; plain and gzipped, joined by step
    with event files of other chunks."""
    pc = load_tool("plot_curves")
    log = tmp_path / "train_L.log"
    log.write_text(_block(10, 0.30) + _block(11, 0.28))
    got = pc.read_log(log)
    assert got["Hit/pos_err"] == {10: 0.30, 11: 0.28}
    assert got["Train/mean_reward"] == {10: 601.19, 11: 601.19}
    assert got["Train/mean_episode_length"][11] == 447.36 and got["Policy/mean_std"][10] == 0.69
    assert got["Loss/value"][10] == 94.7392 and got["Perf/total_fps"][10] == 207049
    assert got["Episode/falls_after_last_instant_per_episode"][11] == 0.0
    assert got["Episode/jumps"][10] == 2.0  # rsl-rl's "Mean episode <key>" for keys without "/"
    assert not any("time" in t.lower() or "steps" in t.lower() for t in got)  # not scalars
    gz = tmp_path / "train_M.log.gz"
    gz.write_bytes(gzip.compress(_block(13, 0.20).encode()))
    ev = _events(tmp_path / "ev", "Hit/pos_err", [12])
    joined = pc.read_scalars([str(log), ev, str(gz)], ["Hit/pos_err"])["Hit/pos_err"]
    assert joined == [(10, 0.30), (11, 0.28), (12, 12.0), (13, 0.20)]


def test_gzipped_event_files_are_read_alone_and_in_a_folder(load_tool, tmp_path):
    """``tools/device_bg.sh collect`` gzips large event files; they read as the plain ones."""
    pc = load_tool("plot_curves")
    (ev,) = (Path(_events(tmp_path / "a", "Hit/pos_err", [1, 2]))).glob("events.out.tfevents.*")
    gz = tmp_path / "b" / f"L_{ev.name}.gz"
    gz.parent.mkdir()
    gz.write_bytes(gzip.compress(ev.read_bytes()))
    want = [(1, 1.0), (2, 2.0)]
    assert pc.read_scalars([str(gz)], ["Hit/pos_err"])["Hit/pos_err"] == want
    assert pc.read_scalars([str(gz.parent)], ["Hit/pos_err"])["Hit/pos_err"] == want
    assert pc.read_scalars([str(gz.parent)])["Hit/pos_err"] == want  # every tag
