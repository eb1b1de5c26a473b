"""Where a rollout's time goes (policy, env step, bookkeeping), without host syncs per step.

``RolloutTimer(device, enabled=True)``: call :meth:`start` before the rollout, :meth:`mark`
with a section name after each section, :meth:`flush` once after the rollout. On CUDA each mark
records an event on the current stream and ``flush`` reads the intervals after one
synchronisation (the runner already syncs there for its episode stats), so the timed loop runs
as it does untimed: the sections are intervals of the GPU's timeline, idle gaps included, which
is where the wall time of a launch-bound loop goes. On the CPU, ``time.perf_counter``.
Disabled (the default in training), every call returns at once.
"""

from __future__ import annotations

import time

import torch


class RolloutTimer:
    def __init__(self, device: str | torch.device, enabled: bool = False):
        self.enabled = enabled
        self.cuda = torch.device(device).type == "cuda"
        self.totals: dict[str, float] = {}  # seconds per section, summed over flushed rollouts
        self._marks: list[tuple[str, object]] = []

    def _now(self):
        if self.cuda:
            ev = torch.cuda.Event(enable_timing=True)
            ev.record()
            return ev
        return time.perf_counter()

    def start(self) -> None:
        if self.enabled:
            self._marks = [("", self._now())]

    def mark(self, name: str) -> None:
        """End of section ``name``: it ran since the previous mark (or :meth:`start`)."""
        if self.enabled:
            self._marks.append((name, self._now()))

    def flush(self) -> dict[str, float]:
        """Adds this rollout's sections to :attr:`totals`; returns this rollout's seconds."""
        if not self.enabled or len(self._marks) < 2:
            return {}
        if self.cuda:
            self._marks[-1][1].synchronize()
        out: dict[str, float] = {}
        for (_, a), (name, b) in zip(self._marks[:-1], self._marks[1:]):
            dt = a.elapsed_time(b) / 1000.0 if self.cuda else b - a
            out[name] = out.get(name, 0.0) + dt
        for k, v in out.items():
            self.totals[k] = self.totals.get(k, 0.0) + v
        self._marks = []
        return out
