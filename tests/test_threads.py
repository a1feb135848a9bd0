"""The batched envs' thread count (issue 16): chosen by measurement, never slower than one
thread, probes of the worse count amortised, results independent of the count."""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np
import pytest

import nonholo_envs  # noqa: F401
from nonholo_envs.envs._threads import PROBE_EVERY, WARMUP, ThreadChooser

TWO = numba.config.NUMBA_NUM_THREADS >= 2


def _drive(chooser: ThreadChooser, cost: dict[int, float], steps: int) -> dict[int, int]:
    used = {k: 0 for k in chooser.options}
    for _ in range(steps):
        k = chooser.choose()
        used[k] += 1
        chooser.record(k, cost[k])
    return used


@pytest.mark.skipif(not TWO, reason="one numba thread")
def test_a_collapsed_thread_count_is_left_and_probed_rarely():
    chooser = ThreadChooser()
    most = chooser.options[-1]
    cost = {1: 1.0, most: 30.0}  # two threads 30x slower: a descheduled thread
    used = _drive(chooser, cost, 5000)
    assert chooser.current == 1
    spent = used[1] * cost[1] + used[most] * cost[most]
    # the warm-up, then probes costing ~1/PROBE_EVERY of the time
    assert spent <= 5000 * cost[1] * (1 + 1.5 / PROBE_EVERY) + WARMUP * cost[most]


@pytest.mark.skipif(not TWO, reason="one numba thread")
def test_the_faster_count_is_kept_and_a_change_of_load_is_followed():
    chooser = ThreadChooser()
    most = chooser.options[-1]
    used = _drive(chooser, {1: 1.0, most: 0.6}, 1000)
    assert chooser.current == most and used[most] > 0.9 * 1000
    _drive(chooser, {1: 1.0, most: 5.0}, 20 * PROBE_EVERY)  # load arrives
    assert chooser.current == 1
    _drive(chooser, {1: 1.0, most: 0.6}, 60 * PROBE_EVERY)  # and goes
    assert chooser.current == most


@pytest.mark.skipif(not TWO, reason="one numba thread")
@pytest.mark.parametrize("drift", [1.02, 1 / 1.02])
def test_the_choice_follows_the_cost_per_substep_while_the_work_drifts(drift):
    """Envs reset together spin their rotors up together, so a step's substeps drift over
    an episode: a probe of the other count then meets dearer (or cheaper) steps than the
    current count's running cost was taken on.  Per step, the slower count would look
    faster after each probe (work rising) or the probes would come ever more rarely (work
    falling); per substep neither."""
    chooser = ThreadChooser()
    most = chooser.options[-1]
    per_substep = {1: 1.0, most: 0.7}
    work, used = 100.0, {1: 0, most: 0}
    for _ in range(600):
        k = chooser.choose()
        used[k] += 1
        chooser.record(k, per_substep[k] * work, work)
        work *= drift
    assert chooser.current == most
    assert used[1] <= WARMUP + 600 / PROBE_EVERY
    if drift > 1:  # per step, on the same steps: each probe of one thread looks cheaper
        chooser, work, wrong = ThreadChooser(), 100.0, 0
        for _ in range(600):
            k = chooser.choose()
            wrong += k == 1
            chooser.record(k, per_substep[k] * work)
            work *= drift
        assert wrong > 2 * used[1]


def test_a_step_without_work_is_not_counted():
    chooser = ThreadChooser(1)
    chooser.record(1, 0.5, work=4.0)
    chooser.record(1, 9.0, work=0.0)  # no substep integrated (every active env failed at once)
    assert chooser.cost[1] == 0.125 and chooser.samples[1] == 1


def test_a_fixed_count_and_bad_counts():
    assert ThreadChooser(1).choose() == 1
    with pytest.raises(ValueError, match="num_threads must be an integer in 1.."):
        ThreadChooser(0)
    with pytest.raises(ValueError, match="num_threads must be an integer in 1.."):
        gym.make_vec("nonholo/CraneTransport-v1", num_envs=2,
                     vectorization_mode="vector_entry_point", num_threads=99)


@pytest.mark.parametrize("env_id", ["nonholo/DiskTrack-v1", "nonholo/CraneTransport-v1"])
def test_steps_do_not_depend_on_the_thread_count(env_id):
    runs = []
    for threads in (1, None):
        envs = gym.make_vec(env_id, num_envs=40, vectorization_mode="vector_entry_point",
                            num_threads=threads)
        envs.reset(seed=3)
        rng = np.random.default_rng(0)
        for _ in range(12):
            obs, rew, *_ = envs.step(rng.uniform(-1, 1, envs.action_space.shape)
                                     .astype(np.float32))
        runs.append((obs, rew))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


_SHOW_WAIT_POLICY = r'''
import ctypes, sys
if sys.argv[1:] == ["torch"]:
    import torch  # noqa: F401  (loads GNU OpenMP before the package can set its policy)
import numpy as np, nonholo_envs, numba
from numba import njit, prange

@njit(parallel=True)
def f(a):
    for i in prange(a.shape[0]):
        a[i] += 1

f(np.zeros(100))
print(numba.threading_layer())
if numba.threading_layer() == "omp":
    path = next(line.split()[-1] for line in open("/proc/self/maps") if "libgomp" in line)
    ctypes.CDLL(path).omp_display_env(1)  # the runtime's ICVs (verbose), to stderr
'''


@pytest.mark.parametrize("user", [None, "ACTIVE"])
def test_numbas_openmp_threads_spin_briefly_unless_the_user_chose(user):
    """OpenMP threads spinning for GNU's default 300,000 iterations collapse two-thread steps
    under load, and threads that never spin pay a wake-up per region (see
    ``nonholo_envs._openmp_wait_policy``): the package bounds numba's runtime's spin, and
    keeps a user's own choice."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    if user:
        env["OMP_WAIT_POLICY"] = user
    out = subprocess.run([sys.executable, "-c", _SHOW_WAIT_POLICY], capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    if out.stdout.split()[0] != "omp":
        pytest.skip("numba's threading layer is not OpenMP")
    # libgomp shows an unset policy as PASSIVE: its spin count tells them apart (300,000 by
    # default, 0 when passive, 30 billion when active)
    assert f"OMP_WAIT_POLICY = '{user or 'PASSIVE'}'" in out.stderr, out.stderr
    spin = out.stderr.split("GOMP_SPINCOUNT = '")[1].split("'")[0]
    if user is None:
        assert int(spin) == int(nonholo_envs.OPENMP_SPIN), out.stderr
    else:
        assert int(spin) > 300_000, out.stderr


@pytest.mark.parametrize(("first", "user", "layer"), [
    ("torch", None, "workqueue"), ("nonholo_envs", None, "omp"), ("torch", "omp", "omp")])
def test_an_openmp_runtime_loaded_before_the_package_gets_numba_its_own_pool(first, user, layer):
    """`import torch` before `import nonholo_envs` loads GNU OpenMP before the passive policy
    is set, and numba's threads would share its spinning runtime (SAC trained 7-10x slower
    under load): the package then gives numba the workqueue layer, unless the user chose a
    layer."""
    import os
    import subprocess
    import sys

    pytest.importorskip("torch")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "NUMBA_THREADING_LAYER")}
    if user:
        env["NUMBA_THREADING_LAYER"] = user
    out = subprocess.run([sys.executable, "-c", _SHOW_WAIT_POLICY, first], capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    if first == "nonholo_envs" and out.stdout.split()[0] != "omp":
        pytest.skip("numba's threading layer is not OpenMP here")
    assert out.stdout.split()[0] == layer, out.stdout + out.stderr


@pytest.mark.skipif(not TWO, reason="one numba thread")
def test_one_slow_first_step_does_not_decide_the_count():
    """The env's first step loads the kernels and the first two-thread step starts OpenMP's
    pool: timings far above a later step's.  With a running mean such an outlier kept one
    thread "the slow count" for thousands of steps (two threads chosen in 1999 of 2000 steps
    at 64 envs, where one was faster); the median of the recent timings sets it aside."""
    chooser = ThreadChooser()
    most = chooser.options[-1]
    assert chooser.choose() == 1  # the warm-up starts with one thread
    chooser.record(1, 100.0)  # ... whose first step is the slow one
    used = _drive(chooser, {1: 1.0, most: 1.3}, 500)
    assert chooser.current == 1
    assert used[most] <= WARMUP + 500 / PROBE_EVERY
