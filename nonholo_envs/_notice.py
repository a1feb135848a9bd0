"""A one-line notice while the compiled kernels are being prepared.

The first use of the environments in a fresh installation (or after an update) compiles their
numba kernels for tens of seconds, a minute for the batched envs; numba caches them, and later
processes load them in a second or two.  Without a word that first wait looks like a hang.
"""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager

#: seconds a first use may take before the notice is printed
NOTICE_AFTER = 3.0
_done: set[str] = set()
_said: set[str] = set()


def _announce(what: str) -> None:
    if what not in _said:  # once per kind of kernel, however many blocks are slow
        _said.add(what)
        print(f"nonholo_envs: compiling the {what} kernels (first use after an install or an "
              f"update: up to a minute; numba caches them, so later runs start at once)",
              file=sys.stderr, flush=True)


@contextmanager
def first_use_notice(what: str, key: str | None = None):
    """Print one line to stderr if the first run of the block ``key`` (default ``what``) in
    this process takes longer than :data:`NOTICE_AFTER` seconds (the kernels of ``what`` are
    compiling); later runs pass straight through."""
    key = what if key is None else key
    if key in _done:
        yield
        return
    timer = threading.Timer(NOTICE_AFTER, _announce, args=(what,))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        _done.add(key)


class FirstUseNotice:
    """Mixin of the envs: ``reset`` and ``step`` run the class's ``_reset`` / ``_step``, the
    first ones inside :func:`first_use_notice` (``notice_label`` names the kernels)."""

    notice_label = "environment"
    _warm = False  # a step ran: the kernels are compiled

    def reset(self, *, seed=None, options=None):
        with first_use_notice(self.notice_label, f"{type(self).__name__}.reset"):
            return self._reset(seed=seed, options=options)

    def step(self, action):
        if self._warm:
            return self._step(action)
        with first_use_notice(self.notice_label, f"{type(self).__name__}.step"):
            out = self._step(action)
        self._warm = True
        return out
