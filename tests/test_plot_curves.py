"""tools/plot_curves.py: chunks joined by step, and branched runs overlaid with --run."""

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
