"""One env step as CUDA graphs: the torch work between the Warp launches, captured once.

A control step of :class:`~badminton_rl.envs.badminton.BadmintonEnv` is a fixed sequence of
*segments*: torch code (actions, state, rewards, terminations, observations) and Warp launches
(the decimated physics, ``reset_data``, ``forward``), which are already CUDA graphs of their
own. Launched one kernel at a time, the torch segments cost ~600 launches per step, which at
4096 worlds is more time than the physics. :class:`StepGraphs` captures every torch segment
as a ``torch.cuda.CUDAGraph`` (one memory pool for all, so tensors made in one segment and
read in a later one keep their addresses) and replays the sequence: a step becomes seven
launches.

What the segments must obey (and the env's do): no host synchronisation, no Python-side state
that changes from step to step (a replay runs no Python), every buffer carried from one step
to the next updated in place, random numbers from the default CUDA generator (the one a
capture registers), and the same Python code path at every step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch
from torch.utils._pytree import tree_leaves

from badminton_rl.capture import no_gc_during_capture

Segment = tuple[str, Callable[[], None]]  # ("torch" | "warp", function)


class StepGraphs:
    def __init__(self, plan: Sequence[Segment], stream: torch.cuda.Stream):
        for kind, _ in plan:
            if kind not in ("torch", "warp"):
                raise ValueError(f"segment kind must be 'torch' or 'warp', got {kind!r}")
        self.plan = list(plan)
        self.stream = stream
        self._replay: list[Callable[[], None]] = []
        self.graphs: list[torch.cuda.CUDAGraph] = []

    def capture(self) -> None:
        """Capture the torch segments in order (nothing runs: run :meth:`replay` next)."""
        pool = torch.cuda.graph_pool_handle()
        seq = []
        with no_gc_during_capture():
            for kind, fn in self.plan:
                if kind == "warp":
                    seq.append(fn)
                    continue
                g = torch.cuda.CUDAGraph()
                with torch.cuda.graph(g, pool=pool, stream=self.stream,
                                      capture_error_mode="thread_local"):
                    fn()
                self.graphs.append(g)
                seq.append(g.replay)
        self._replay = seq

    def capture_and_run(self) -> None:
        """Capture, then run the step once (the step in which the capture happens)."""
        self.capture()
        self.replay()

    def replay(self) -> None:
        for fn in self._replay:
            fn()

    @staticmethod
    def run_eager(plan: Sequence[Segment]) -> None:
        for _, fn in plan:
            fn()


# ------------------------------------------------------------------------------- CPU emulation
# Ops whose result the host would have to read (a sync, not capturable) or whose output shape
# depends on data (not capturable), and tensors made from Python data other than 0-d scalars (on
# a GPU an H2D copy from pageable memory, not capturable either, and frozen at capture if it were).
_NOT_CAPTURABLE = ("_local_scalar_dense", "item", "is_nonzero", "nonzero", "masked_select",
                   "unique", "_unique", "_unique2", "lift_fresh", "lift_fresh_copy")


class GraphSafetyError(RuntimeError):
    """A captured segment does what a CUDA graph cannot replay."""


class EmulatedGraphs(StepGraphs):
    """What :class:`StepGraphs` does to the env step, on any device (tests on the CPU).

    A CUDA graph replays the recorded kernels on the recorded memory and runs no Python. This
    records every torch operator of each torch segment (``TorchDispatchMode``) during one real
    step, and each replay re-executes exactly those operators on exactly those tensors, writing
    each result into the tensor recorded for it; the Warp segments are called as usual. So a
    segment that keeps Python-side state, rebinds a carried buffer instead of updating it in
    place, or changes its path from step to step, goes stale here as it would on a GPU, and an
    operator that needs the host (``.item()``, ``nonzero``, a tensor from Python data) raises
    :class:`GraphSafetyError` at the recording.
    """

    def capture(self) -> None:
        raise RuntimeError("EmulatedGraphs records while running: call capture_and_run()")

    def capture_and_run(self) -> None:
        from torch.utils._python_dispatch import TorchDispatchMode

        tapes: list[list] = []

        class _Record(TorchDispatchMode):
            def __init__(self, tape):
                super().__init__()
                self.tape = tape

            def __torch_dispatch__(self, func, types, args=(), kwargs=None):
                kwargs = kwargs or {}
                name = func.__name__.split(".")[0]
                # a Python scalar written into a tensor (x[:, 2] = -1.0) is a 0-d constant: a
                # capture bakes it in, and so does the replay here (it re-reads the recorded one)
                scalar = name.startswith("lift_fresh") and args[0].dim() == 0
                if name in _NOT_CAPTURABLE and not scalar:
                    raise GraphSafetyError(
                        f"torch op {func} in a captured segment: a CUDA graph cannot replay it "
                        "(it needs the host, or its output shape depends on the data)")
                out = func(*args, **kwargs)
                self.tape.append((func, args, kwargs, out))
                return out

        seq = []
        for kind, fn in self.plan:
            if kind == "warp":
                fn()
                seq.append(fn)
                continue
            tape: list = []
            with _Record(tape):
                fn()
            tapes.append(tape)
            seq.append(lambda tape=tape: _replay_tape(tape))
        self._replay = seq
        self.graphs = tapes


def _replay_tape(tape: list) -> None:
    for func, args, kwargs, out in tape:
        new = func(*args, **kwargs)
        for old_t, new_t in zip(tree_leaves(out), tree_leaves(new)):
            if isinstance(old_t, torch.Tensor) and old_t is not new_t:
                old_t.copy_(new_t)
