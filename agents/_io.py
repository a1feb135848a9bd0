"""Writing the tools' files: atomically, and never through a symlink at the destination."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``:
    a crash never leaves half a file, and a symlink at ``path`` is replaced, not followed (a
    link planted in an output folder cannot redirect the write)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path: str | Path, text: str) -> Path:
    """:func:`write_bytes` of UTF-8 ``text``."""
    return write_bytes(path, text.encode())


def jsonable(obj: Any) -> Any:
    """``obj`` as JSON data (what JSON lacks, e.g. parameter objects, by its ``repr``): what
    a record stores of env kwargs and hyperparameters."""
    return json.loads(json.dumps(obj, default=repr))


def write_json(path: str | Path, obj: Any) -> Path:
    """:func:`write_text` of ``obj`` as indented JSON (values JSON lacks as their ``str``)."""
    return write_text(path, json.dumps(obj, indent=2, default=str) + "\n")


def save_figure(fig, path: str | Path, dpi: int = 90) -> Path:
    """Save a matplotlib figure as PNG with :func:`write_bytes`."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return write_bytes(path, buf.getvalue())


#: fixed colours of the analytic policies and the reference, in every figure of every run
POLICY_COLORS = {"reference": "black", "thesis": "tab:red", "lean": "tab:blue",
                 "plan-lqr": "tab:purple", "random": "tab:gray"}
_LEARNED_PALETTE = ("tab:green", "tab:orange", "tab:brown", "tab:pink", "tab:olive",
                    "tab:cyan", "darkgoldenrod", "teal", "navy", "crimson")


def policy_color(name: str) -> str:
    """The colour of policy ``name``: fixed for the analytic ones (:data:`POLICY_COLORS`),
    and for any other name one of a palette chosen by a checksum of the name, so that a
    policy has the same colour in every report."""
    import zlib

    base = name.split("/")[0] if name.split("/")[0] in POLICY_COLORS else name
    if base in POLICY_COLORS:
        return POLICY_COLORS[base]
    return _LEARNED_PALETTE[zlib.crc32(name.encode()) % len(_LEARNED_PALETTE)]
