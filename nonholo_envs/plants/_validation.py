"""Input checks shared by the plants: shapes, batching and finiteness."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np


def as_batch(value, n: int, name: str) -> tuple[np.ndarray, bool]:
    """Return ``value`` as a C-contiguous float64 array of shape (N, n) and whether it was 1-D.

    Raises
    ------
    ValueError
        If the shape is neither (n,) nor (N, n), or if any entry is NaN or infinite.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == n:
        single = True
        arr = arr.reshape(1, n)
    elif arr.ndim == 2 and arr.shape[1] == n:
        single = False
    else:
        raise ValueError(f"{name} must have shape ({n},) or (N, {n}); got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got NaN or infinite entries")
    return np.ascontiguousarray(arr), single


def same_batch(name_a: str, a: np.ndarray, name_b: str, b: np.ndarray) -> None:
    """Check that two batched inputs have the same batch size."""
    if a.shape[0] != b.shape[0]:
        raise ValueError(
            f"{name_a} and {name_b} must have the same batch size; "
            f"got {a.shape[0]} and {b.shape[0]}"
        )


def as_batches(*inputs: tuple[object, int, str]) -> tuple[list[np.ndarray], bool]:
    """:func:`as_batch` of each ``(value, n, name)``, checked to share one batch size.

    Returns the arrays and whether the first input was 1-D.
    """
    arrays: list[np.ndarray] = []
    single = False
    for value, n, name in inputs:
        arr, one = as_batch(value, n, name)
        if arrays:
            same_batch(inputs[0][2], arrays[0], name, arr)
        else:
            single = one
        arrays.append(arr)
    return arrays, single


def check_positive_fields(obj, names: tuple[str, ...]) -> None:
    """Raise ValueError naming the first field of ``names`` that is not finite and > 0."""
    for name in names:
        v = getattr(obj, name)
        if v is None or (type(v) is float and 0.0 < v < math.inf):  # (the common case, fast)
            continue
        if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool):
            raise ValueError(f"{type(obj).__name__}.{name} must be a real number, got {v!r}")
        if not (math.isfinite(v) and v > 0):
            raise ValueError(
                f"{type(obj).__name__}.{name} must be finite and > 0 (a physical mass, length "
                f"or inertia), got {v!r}"
            )


def check_nonnegative_field(obj, name: str) -> None:
    """Raise ValueError if the field is not a finite number >= 0 (used for g)."""
    v = getattr(obj, name)
    if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) and v >= 0):
        raise ValueError(f"{type(obj).__name__}.{name} must be finite and >= 0, got {v!r}")


def field_names(obj) -> tuple[str, ...]:
    """Names of the dataclass fields of ``obj``."""
    return tuple(f.name for f in fields(obj))
