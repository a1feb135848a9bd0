"""Optional dependencies: which extra brings what, and a one-line error when one is missing.

The core (``pip install nonholo-envs``) is what the environments, plants and analytic
controllers need: numpy, scipy, numba, gymnasium, matplotlib.  Training and learned agents
need the ``train`` extra, ``nonholo benchmark`` the ``benchmark`` extra, video recording the
``video`` extra (see ``pyproject.toml``).
"""

from __future__ import annotations

import importlib.util

#: extra -> the modules it brings that the code imports
EXTRAS: dict[str, tuple[str, ...]] = {
    "train": ("torch", "stable_baselines3", "yaml", "tensorboard"),
    "benchmark": ("ray", "rliable", "pandas", "yaml"),
    "video": ("moviepy",),
    "docs": ("mkdocs", "mkdocstrings"),
    "derive": ("sympy",),
}

#: how to get the CPU build of torch (a bare ``pip install torch`` on Linux pulls CUDA)
TORCH_CPU = "pip install torch --index-url https://download.pytorch.org/whl/cpu"


class MissingExtraError(ImportError, ValueError):
    """An optional dependency is not installed (an ImportError, and a ValueError so that the
    command line reports it as a user error in one line)."""


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a finder refusing it, or a module without a spec
        return False


def require(extra: str, what: str) -> None:
    """Raise :class:`MissingExtraError` naming ``extra`` and the install command unless every
    module of :data:`EXTRAS` ``[extra]`` is importable.

    Parameters
    ----------
    extra : str
        A key of :data:`EXTRAS`.
    what : str
        What needs it, for the message, e.g. ``"nonholo train"``.
    """
    missing = [m for m in EXTRAS[extra] if not _installed(m)]
    if missing:
        torch = f" (torch's CPU build first: {TORCH_CPU})" if "torch" in missing else ""
        raise MissingExtraError(f"{what} needs the '{extra}' extra ({', '.join(missing)} not "
                           f"installed): pip install 'nonholo-envs[{extra}]'{torch}",
                           name=missing[0])
