"""The batched envs' thread count, chosen by measurement so that it is never slower than one.

A numba parallel region with two threads waits for both: when another process (a second
training, Ray's other trials, torch's own threads) holds a core, a step took 10-100 times as
long as on one thread (measured here: 5.6k against 120k env-steps/s).  The main cause was
OpenMP's spin-waiting, which the package turns off at import (``nonholo_envs.
_openmp_wait_policy``: under load two threads are then about as fast as one or faster).
Which count is faster still depends on the load of the moment, so each batched env times its
steps under each count and uses the faster, probing the other now and then (the worse it
was, the more rarely: the probes cost at most ``1 / PROBE_EVERY`` of the time).  A step's time
is taken per unit of its work (the substeps it integrated): the work of a step changes with
the state (the rotors' rates set the disk's substeps, and envs reset together drift
together), and a probe compared per step would set one count's latest step against the
other's older, cheaper or dearer ones.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass

import numba

#: steps between probes of the other thread count when both cost the same (scaled by the
#: ratio of their costs when one is worse)
PROBE_EVERY = 32
#: the longest interval between probes
PROBE_MAX = 4096
#: weight of a new timing in the running cost
ALPHA = 0.25
#: timings of each count taken before choosing
WARMUP = 3


class ThreadChooser:
    """Chooses numba's thread count for each batched step (1 or the most numba has, or a
    fixed ``threads``) from the running cost per step under each.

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
        self.current = self.options[-1]
        self._next_probe = PROBE_EVERY
        self._steps = 0

    def choose(self) -> int:
        """The thread count for the next step."""
        self._steps += 1
        if len(self.options) == 1:
            return self.options[0]
        for k in self.options:  # warm-up: time each count a few times, alternating
            if self.samples[k] < WARMUP:
                return k
        best = min(self.options, key=lambda k: self.cost[k])
        if self._steps >= self._next_probe:
            other = next(k for k in self.options if k != best)
            ratio = self.cost[other] / max(self.cost[best], 1e-12)
            self._next_probe = self._steps + int(min(PROBE_MAX, PROBE_EVERY * max(1.0, ratio)))
            return other
        return best

    def record(self, threads: int, seconds: float, work: float = 1.0) -> None:
        """Fold the duration of a step run with ``threads`` into that count's running cost
        per unit of ``work`` (the step's substeps; a step without work is not counted)."""
        if not work > 0:
            return
        rate = seconds / work
        old = self.cost[threads]
        self.cost[threads] = rate if old is None else (1 - ALPHA) * old + ALPHA * rate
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
