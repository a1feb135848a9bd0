"""The batched envs' thread count, chosen by measurement so that it is never slower than one.

A numba parallel region with two threads waits for both: when another process (a second
training, Ray's other trials, torch's own threads) holds a core, a step took 10-100 times as
long as on one thread (measured here: 5.6k against 120k env-steps/s). The main cause was
OpenMP's long spin-waiting, which the package bounds at import (``nonholo_envs.
_openmp_wait_policy``); under load a bounded spin still makes two threads slower than one
(at 64 envs beside one busy process: 27-37k against 69-93k env-steps/s). Which count is
faster still depends on the load of the moment, so each batched env times its steps under
each count and uses the faster, probing the other now and then (the worse it was, the more
rarely: the probes cost at most ``1 / PROBE_EVERY`` of the time). A step's time is taken per
unit of its work (the substeps it integrated): the work of a step changes with the state
(the rotors' rates set the disk's substeps, and envs reset together drift together), and a
probe compared per step would set one count's latest step against the other's older, cheaper
or dearer ones. Each count's cost is the median of its last ``WINDOW`` timings, so that one
outlier does not decide: the env's first step (kernels loaded from numba's cache) and the
first step on two threads (OpenMP starting its pool) take far longer than later ones, and
with a running mean their count stayed "the slow one" for thousands of steps (measured at N
= 64: one thread's mean stood at 37 times its cost per substep after the warm-up, and two
threads ran 1999 of 2000 steps, 12% slower than one).
"""

from __future__ import annotations

import statistics
import time
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass

import numba

#: steps between probes of the other thread count when both cost the same (scaled by the
#: ratio of their costs when one is worse)
PROBE_EVERY = 32
#: the longest interval between probes
PROBE_MAX = 4096
#: timings per count whose median is its cost
WINDOW = 5
#: timings of each count taken (alternating) before choosing
WARMUP = 3


class ThreadChooser:
    """Chooses numba's thread count for each batched step (1 or the most numba has, or a
    fixed ``threads``) from the recent cost per substep under each.

    Parameters
    ----------
    threads : int or None
        A fixed count (1 ... numba's NUMBA_NUM_THREADS), or None to choose by measurement.
    """

    def __init__(self, threads: int | None = None) -> None:
        most = numba.config.NUMBA_NUM_THREADS
        if threads is not None:
            if not (isinstance(threads, int) and 1 <= threads <= most):
                raise ValueError(f"num_threads must be an integer in 1..{most} (numba's "
                                 f"NUMBA_NUM_THREADS) or None to choose, got {threads!r}")
            self.options: tuple[int, ...] = (threads,)
        else:
            self.options = (1, most) if most > 1 else (1,)
        self.cost: dict[int, float | None] = {k: None for k in self.options}
        self.samples = {k: 0 for k in self.options}
        self._recent = {k: deque(maxlen=WINDOW) for k in self.options}
        self.current = self.options[-1]
        self._next_probe = PROBE_EVERY
        self._steps = 0

    def choose(self) -> int:
        """The thread count for the next step."""
        self._steps += 1
        if len(self.options) == 1:
            return self.options[0]
        fewest = min(self.options, key=lambda k: self.samples[k])
        if self.samples[fewest] < WARMUP:  # warm-up: time each count a few times, alternating
            return fewest
        best = min(self.options, key=lambda k: self.cost[k])
        if self._steps >= self._next_probe:
            other = next(k for k in self.options if k != best)
            ratio = self.cost[other] / max(self.cost[best], 1e-12)
            self._next_probe = self._steps + int(min(PROBE_MAX, PROBE_EVERY * max(1.0, ratio)))
            return other
        return best

    def record(self, threads: int, seconds: float, work: float = 1.0) -> None:
        """Take the duration of a step run with ``threads`` into that count's cost per unit
        of ``work`` (the step's substeps; a step without work is not counted): the median of
        its last ``WINDOW`` timings."""
        if not work > 0:
            return
        recent = self._recent[threads]
        recent.append(seconds / work)
        self.cost[threads] = statistics.median(recent)
        self.samples[threads] += 1
        if all(self.samples[k] >= WARMUP for k in self.options):
            self.current = min(self.options, key=lambda k: self.cost[k])

    @contextmanager
    def run(self):
        """Run the block (one batched step's compiled work) under the chosen count, timed;
        the block sets the :class:`StepTiming`'s ``work`` it yields (default 1)."""
        timing = StepTiming(self.choose())
        before = numba.get_num_threads()
        numba.set_num_threads(timing.threads)
        t0 = time.perf_counter()
        try:
            yield timing
        finally:
            self.record(timing.threads, time.perf_counter() - t0, timing.work)
            numba.set_num_threads(before)


@dataclass
class StepTiming:
    """What :meth:`ThreadChooser.run` times: the thread count it runs the step with, and the
    step's work (its substeps), which the step sets."""

    threads: int
    work: float = 1.0
