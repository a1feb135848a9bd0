"""A file lock around numba's on-disk cache index for this project's kernels.

numba's ``IndexDataCacheFile.save`` reads a function's index, picks the next free data file
name, writes the index and then the data.  Two processes compiling different overloads of one
function at the same moment can both pick ``.1.nbc``: the index then names one overload and
the file holds the other's machine code, and the next process that loads it crashes (seen as a
segfault in a loaded CI run with two pytest workers).  :func:`install` serialises those reads
and writes across processes with ``flock`` on a lock file beside each index, for the caches
of this project's packages only (other numba code in the process is left as it is).
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

_ROOTS: tuple[str, ...] = ()


def _ours(path: str) -> bool:
    path = os.path.realpath(path)
    return any(path == root or path.startswith(root + os.sep) for root in _ROOTS)


def install(roots: list[str | Path]) -> bool:
    """Lock the cache index of every numba function whose cache lives under ``roots`` (the
    package directories and the cache directory); True if installed (POSIX), False where
    ``fcntl`` is missing (numba's behaviour unchanged)."""
    global _ROOTS
    try:
        import fcntl
    except ImportError:
        return False
    from numba.core import caching

    _ROOTS = tuple(sorted({*_ROOTS, *(os.path.realpath(r) for r in roots)}))
    cls = caching.IndexDataCacheFile
    if getattr(cls, "_nonholo_locked", False):
        return True
    save, load = cls.save, cls.load

    @contextmanager
    def locked(self, mode: int):
        if not _ours(self._cache_path):
            yield
            return
        os.makedirs(self._cache_path, exist_ok=True)
        with open(self._index_path + ".lock", "a") as handle:
            fcntl.flock(handle, mode)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def locked_save(self, key, data):
        with locked(self, fcntl.LOCK_EX):
            return save(self, key, data)

    def locked_load(self, key):
        with locked(self, fcntl.LOCK_SH):
            return load(self, key)

    cls.save, cls.load = locked_save, locked_load
    cls._nonholo_locked = True
    return True
