"""Progress of long work on stderr, for the commands that run for minutes (compare, card,
reproduce, imitate).

Quiet for work that ends within ``after`` seconds; on a terminal one line redrawn in place,
elsewhere (a log file, CI) a line at most every ``every`` seconds and a last one at the end.
``NONHOLO_PROGRESS=0`` silences it.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def progress(items: Iterable[T], total: int, what: str, unit: str = "episodes",
             after: float = 2.0, every: float = 15.0, stream=None) -> Iterator[T]:
    """Yield ``items``, telling ``stream`` (default stderr) how far ``what`` has got:
    ``compare lean: 12/20 episodes, 8 s, about 5 s left``."""
    stream = sys.stderr if stream is None else stream
    quiet = os.environ.get("NONHOLO_PROGRESS", "1") == "0"
    tty = hasattr(stream, "isatty") and stream.isatty()
    start = last = time.monotonic()
    shown = False
    done = 0

    def line(final: bool) -> str:
        spent = time.monotonic() - start
        left = (f", about {spent / done * (total - done):.0f} s left"
                if 0 < done < total and not final else "")
        return f"{what}: {done}/{total} {unit}, {spent:.0f} s{left}"

    for item in items:
        yield item
        done += 1
        now = time.monotonic()
        if quiet or now - start < after:
            continue
        if tty and (now - last > 0.2 or done == total):
            stream.write("\r" + line(False).ljust(70))
            stream.flush()
            shown, last = True, now
        elif not tty and (now - last >= every or not shown):
            stream.write(line(False) + "\n")
            stream.flush()
            shown, last = True, now
    if shown:
        stream.write(("\r" + line(True).ljust(70) + "\n") if tty else line(True) + "\n")
        stream.flush()
