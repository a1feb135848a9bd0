"""Run Python code as on a core install: the optional dependencies cannot be imported.

    python tests/without_extras.py -c CODE
    python tests/without_extras.py -m MODULE ARGS...
"""

from __future__ import annotations

import importlib.abc
import runpy
import sys

#: the top-level modules of the extras (pyproject.toml), hidden from the import system
HIDDEN = {"torch", "stable_baselines3", "sb3_contrib", "rl_zoo3", "tensorboard", "yaml",
          "tqdm", "rich", "requests", "platformdirs", "moviepy", "ray", "rliable", "pandas",
          "arch", "sympy", "mkdocs", "mkdocstrings", "mujoco"}


class _Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


if __name__ == "__main__":
    sys.meta_path.insert(0, _Hide())
    if sys.argv[1] == "-c":
        exec(compile(sys.argv[2], "<core>", "exec"), {"__name__": "__main__"})
    else:
        sys.argv = sys.argv[2:]
        runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
