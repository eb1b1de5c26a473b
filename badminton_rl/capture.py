"""A guard for CUDA graph captures: no Python garbage collection while a stream captures.

A capture records every CUDA call made on the device; a call that cannot be recorded (freeing
a graph, ``cudaGraphExecDestroy``, synchronising) invalidates it. Python's cyclic garbage
collector runs whenever allocations cross its threshold, so a capture that allocates Python
objects can set it off, and if it then finalizes an unreachable object that owns a CUDA graph
(an earlier env's ``torch.cuda.CUDAGraph`` or Warp graph, kept alive only by a reference
cycle), that graph is destroyed mid-capture: torch warns ``operation not permitted when stream
is capturing (function reset)`` and the capture fails (Warp: ``CUDA error 901 ... during
capture``). A GPU test that built a second graphed env in one process failed with exactly
these messages on an H100 (TRAINING.md, session 9); this guard is the fix for that reading of
it, not yet confirmed on a GPU.
:func:`no_gc_during_capture` collects first, so such objects go before the capture starts, and
keeps the collector off until it ends. (``torch.cuda.graph`` collects on entry too, but does not
stop a collection during the capture; Warp's ``ScopedCapture`` does neither.)
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def no_gc_during_capture() -> Iterator[None]:
    """Run ``gc.collect()``, then disable the collector for the block; its former state after."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
