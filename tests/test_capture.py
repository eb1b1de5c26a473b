"""The capture guard: collects before, no automatic collection during, state restored after."""

import gc
import weakref

import pytest

from badminton_rl.capture import no_gc_during_capture


class _Owner:  # stands for an object that owns a CUDA graph and is kept only by a cycle
    def __init__(self):
        self.me = self


def test_collects_a_dead_cycle_before_the_block_runs():
    gc.disable()  # so only the guard can collect the cycle
    try:
        o = _Owner()
        freed = []
        weakref.finalize(o, freed.append, "freed")
        del o
        assert freed == []  # the cycle keeps it: refcounting alone does not free it
        with no_gc_during_capture():
            assert freed == ["freed"]
    finally:
        gc.enable()


def test_collector_off_inside_and_restored_after():
    assert gc.isenabled()
    with no_gc_during_capture():
        assert not gc.isenabled()
        # allocations far past the collector's threshold do not set it off
        o = _Owner()
        freed = []
        weakref.finalize(o, freed.append, "freed")
        del o
        junk = [[i] for i in range(50_000)]
        assert freed == [] and len(junk) == 50_000
    assert gc.isenabled()
    gc.collect()
    assert freed == ["freed"]


def test_restores_on_error_and_keeps_a_disabled_collector_disabled():
    with pytest.raises(RuntimeError), no_gc_during_capture():
        raise RuntimeError("capture failed")
    assert gc.isenabled()
    gc.disable()
    try:
        with no_gc_during_capture():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
