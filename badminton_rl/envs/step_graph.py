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

    def replay(self) -> None:
        for fn in self._replay:
            fn()

    @staticmethod
    def run_eager(plan: Sequence[Segment]) -> None:
        for _, fn in plan:
            fn()
