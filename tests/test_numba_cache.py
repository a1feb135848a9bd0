"""numba's cache index under concurrent compilation (nonholo_envs._numba_cache): two
processes compiling different overloads of one function at once keep both entries."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("fcntl")
ROOT = Path(__file__).resolve().parents[1]

MODULE = '''
from numba import njit


@njit(cache=True)
def twice(x):
    return 2 * x
'''

CHILD = '''
import sys
import time

from numba.core import caching

save_index = caching.IndexDataCacheFile._save_index


def slow(self, overloads):  # widen the window between reading and writing the index
    time.sleep(0.5)
    save_index(self, overloads)


caching.IndexDataCacheFile._save_index = slow
sys.path.insert(0, sys.argv[1])
if sys.argv[2] == "locked":
    from nonholo_envs import _numba_cache
    _numba_cache.install([sys.argv[1]])
import racy
print(racy.twice(1 if sys.argv[3] == "int" else 1.5))
'''

LOAD = '''
import sys
sys.path.insert(0, sys.argv[1])
import racy
assert racy.twice(1) == 2 and racy.twice(1.5) == 3.0
print(sum(racy.twice.stats.cache_hits.values()), sum(racy.twice.stats.cache_misses.values()))
'''


def _race(tmp_path: Path, mode: str) -> tuple[int, int]:
    folder = tmp_path / mode
    folder.mkdir()
    (folder / "racy.py").write_text(MODULE)
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    children = [subprocess.Popen([sys.executable, "-c", CHILD, str(folder), mode, kind],
                                 env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True) for kind in ("int", "float")]
    for child in children:
        out, err = child.communicate(timeout=300)
        assert child.returncode == 0, err
    done = subprocess.run([sys.executable, "-c", LOAD, str(folder)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    hits, misses = map(int, done.stdout.split())
    return hits, misses


def test_concurrent_compiles_keep_every_overload_in_the_index(tmp_path):
    hits, misses = _race(tmp_path, "locked")
    assert (hits, misses) == (2, 0)  # both overloads load from the cache
    assert list((tmp_path / "locked" / "__pycache__").glob("*.nbi.lock"))
