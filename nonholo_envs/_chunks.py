"""How the batch kernels cut a batch into parallel chunks.

A ``prange`` over :data:`CHUNKS` chunks rather than over envs lets each chunk allocate its
scratch arrays once; :func:`chunk` gives a chunk's rows.
"""

from __future__ import annotations

from numba import njit

CHUNKS = 64  # parallel chunks of a batch


@njit(cache=True, inline="always")
def chunk(c, n):
    """Rows ``[lo, hi)`` of chunk ``c`` when ``n`` rows are cut into :data:`CHUNKS` chunks."""
    size = (n + CHUNKS - 1) // CHUNKS
    return c * size, min(n, (c + 1) * size)
