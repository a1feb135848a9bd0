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


@contextmanager
def first_use_notice(what: str):
    """Print one line to stderr if the first run of the block for ``what`` in this process
    takes longer than :data:`NOTICE_AFTER` seconds (the kernels are compiling); later runs
    pass straight through."""
    if what in _done:
        yield
        return
    timer = threading.Timer(NOTICE_AFTER, print, args=(
        f"nonholo_envs: compiling the {what} kernels (first use after an install or an "
        f"update: up to a minute; numba caches them, so later runs start at once)",),
        kwargs={"file": sys.stderr, "flush": True})
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        _done.add(what)
