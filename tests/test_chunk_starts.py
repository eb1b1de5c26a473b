"""tools/chunk_starts.py: the dip of a training metric after each start of a chunked run."""

import pytest


def _series(start, values):
    return [(start + i, v) for i, v in enumerate(values)]


def test_a_dip_is_measured_against_the_chunk_before(load_tool):
    cs = load_tool("chunk_starts")
    first = _series(0, [0.2] * 5 + [0.7] * 30)  # its own start, then 0.7
    dip = _series(35, [0.6, 0.1, 0.05, 0.1, 0.2, 0.3, 0.5, 0.65, 0.7, 0.7, 0.7, 0.7, 0.7] + [0.7] * 20)
    clean = _series(68, [0.7] * 25)
    rows = cs.start_costs([first, dip, clean], level=0.9)
    assert rows[0]["reference"] == pytest.approx(0.7)  # the first chunk: its own last 20
    assert rows[1]["start"] == 35 and rows[1]["lowest"] == pytest.approx(0.05)
    # the 5-iteration mean first reaches 0.9 x 0.7 = 0.63 at the 11th value (0.5 0.65 0.7 0.7 0.7)
    assert rows[1]["recovered_after"] == 11
    assert rows[2]["recovered_after"] == 5  # the earliest a 5-iteration mean exists
    assert rows[0]["recovered_after"] == 10  # five values of 0.7 first


def test_a_chunk_that_never_comes_back(load_tool):
    cs = load_tool("chunk_starts")
    rows = cs.start_costs([_series(0, [0.7] * 20), _series(20, [0.1] * 30)])
    assert rows[1]["recovered_after"] is None
    with pytest.raises(ValueError, match="without values"):
        cs.start_costs([[]])
