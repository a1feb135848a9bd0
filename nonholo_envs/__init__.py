"""nonholo-envs: Gymnasium environments for the nonholonomic systems of the dissertation
"Control of the motion of nonholonomic systems" (disk-rod-rotors, articulated crane).

Importing the package registers the environments::

    import gymnasium as gym
    import nonholo_envs  # noqa: F401
    env = gym.make("nonholo/DiskTrack-v0", action_mode="nu")
    envs = gym.make_vec("nonholo/DiskTrack-v0", num_envs=64)   # batched, one compiled call

The plant layer (:mod:`nonholo_envs.plants`, :mod:`nonholo_envs.sim`) does not need Gymnasium;
registration is skipped if Gymnasium is not installed.
"""

import os
import sys
from pathlib import Path

__version__ = "0.1.0"


def numba_cache_dir(package_dir: Path | None = None) -> str | None:
    """Where numba caches the compiled kernels, chosen before they compile.

    ``NUMBA_CACHE_DIR`` if set; else, when the installed package directory is writable (a
    source checkout or a user's venv), numba's default, beside the sources; else a user
    cache directory, ``$XDG_CACHE_HOME/nonholo_envs/numba`` (default ``~/.cache``), set as
    ``NUMBA_CACHE_DIR`` (and as numba's config if numba is already imported).  Returns the
    directory it set or found, None for numba's default.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return os.environ["NUMBA_CACHE_DIR"]
    package_dir = Path(__file__).resolve().parent if package_dir is None else package_dir
    if os.access(package_dir, os.W_OK):
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = os.path.join(base, "nonholo_envs", "numba")
    os.environ["NUMBA_CACHE_DIR"] = path
    if "numba" in sys.modules:
        from numba.core import config

        config.CACHE_DIR = path
    return path


#: GNU OpenMP's spin count between parallel regions that the package sets (see
#: :func:`_openmp_wait_policy`)
OPENMP_SPIN = "10000"


def _openmp_loaded() -> bool:
    """Whether a GNU OpenMP runtime is already loaded in this process (torch loads one)."""
    try:
        with open("/proc/self/maps") as maps:
            return any("libgomp" in line for line in maps)
    except OSError:  # no /proc (not Linux): torch is the usual loader
        return "torch" in sys.modules


def _openmp_wait_policy() -> str:
    """Bound how long numba's OpenMP threads spin between the batched envs' parallel regions.

    GNU OpenMP's default keeps a thread that finished its share spinning for up to ~300,000
    iterations, waiting for the next region.  When another process holds the other core (a
    second training, Ray's concurrent trials) the spinning thread takes the time slice that
    the working thread or that process needs: two threads then ran 10-15x slower than one
    (DiskTrack-v1, 64 envs: 2.5k against 22-42k env-steps/s beside three busy processes).
    Not spinning at all (``OMP_WAIT_POLICY=PASSIVE``, the package's choice until December
    25, 2026) costs every region a wake-up of the sleeping thread: 45-90 us here, which
    made two threads slower than one at 64 envs on an idle machine (a 64-env step's kernel
    takes 250-500 us).  A spin of ``GOMP_SPINCOUNT=10000`` iterations (here it covered gaps of
    300 us between regions, not of 1 ms: longer than the Python between two steps' regions
    at 64 envs) keeps the idle machine's regions without wake-ups; under load the batched
    envs' thread choice (:mod:`nonholo_envs.envs._threads`) falls back to one thread.  Set
    unless the user set ``OMP_WAIT_POLICY`` or ``GOMP_SPINCOUNT``; it must be set before the
    OpenMP runtime loads, hence at import.

    A runtime already loaded (``import torch`` before ``import nonholo_envs``, the usual
    order of a training script) has read its policy, and numba's threads share it: SAC on 16
    batched envs then trained 7-10x slower beside two busy processes.  The package then
    gives numba its own thread pool (the ``workqueue`` layer, whose threads sleep; it sets
    ``NUMBA_THREADING_LAYER=workqueue``) unless the user chose a layer.  Returns the policy
    in effect, or "workqueue".
    """
    if "OMP_WAIT_POLICY" in os.environ or "GOMP_SPINCOUNT" in os.environ:
        spin = os.environ.get("GOMP_SPINCOUNT")
        return os.environ.get("OMP_WAIT_POLICY", f"(GOMP_SPINCOUNT={spin})")
    late = _openmp_loaded()
    os.environ["GOMP_SPINCOUNT"] = OPENMP_SPIN
    if not late or os.environ.get("NUMBA_THREADING_LAYER"):
        return f"(GOMP_SPINCOUNT={OPENMP_SPIN})"
    # the environment, which numba's compiler re-reads (and child processes inherit), and
    # numba's config if numba is already imported; read when numba first starts its threads
    os.environ["NUMBA_THREADING_LAYER"] = "workqueue"
    if "numba" in sys.modules:
        from numba.core import config

        config.THREADING_LAYER = "workqueue"
    return "workqueue"


def _lock_numba_cache() -> None:
    """Serialise numba's cache index reads and writes of this project's kernels across
    processes (:mod:`nonholo_envs._numba_cache`)."""
    from nonholo_envs import _numba_cache

    here = Path(__file__).resolve().parent
    roots = [here, here.parent / "baselines", here.parent / "agents"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        roots.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    try:
        _numba_cache.install(roots)
    except ImportError:  # numba is a core dependency; without it the kernels fail anyway
        pass


numba_cache_dir()
_openmp_wait_policy()
_lock_numba_cache()

#: Registered ids with their entry points, batched vector entry points, default episode
#: lengths (steps) and default kwargs (a version's changed defaults; the class docstrings'
#: version histories say why).
_DISK_TRACK = ("nonholo_envs.envs.disk:DiskTrackEnv",
               "nonholo_envs.envs.vector:DiskTrackVectorEnv")
_DISK_P2P = ("nonholo_envs.envs.disk:DiskPointToPointEnv",
             "nonholo_envs.envs.vector:DiskPointToPointVectorEnv")
_CRANE = ("nonholo_envs.envs.crane:CraneTransportEnv",
          "nonholo_envs.envs.vector:CraneTransportVectorEnv")
ENV_IDS = {
    "nonholo/DiskTrack-v0": (*_DISK_TRACK, 1000, {}),
    "nonholo/DiskTrack-v1": (*_DISK_TRACK, 1000, {"reference": "random_turns",
                                                  "max_tracking_error": 5.0}),
    "nonholo/DiskTrack-v2": (*_DISK_TRACK, 1000, {"reference": "moderate_turns",
                                                  "max_tracking_error": 5.0}),
    "nonholo/DiskPointToPoint-v0": (*_DISK_P2P, 500, {}),
    "nonholo/DiskPointToPoint-v1": (*_DISK_P2P, 600, {"target_range": 4.0,
                                                      "t_f_range": (8.0, 12.0)}),
    "nonholo/CraneTransport-v0": (*_CRANE, 200, {}),
    "nonholo/CraneTransport-v1": (*_CRANE, 200, {"x_f_range": (10.0, 20.0),
                                                 "start_std": (0.03, 0.015),
                                                 "randomize": {"M": 0.2}}),
}


def task_name(env_id: str) -> str:
    """The task of a registered id, its name without namespace and version
    (``"nonholo/DiskTrack-v1"`` -> ``"DiskTrack"``): what controllers and tools key on."""
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env {env_id!r}; registered: {', '.join(ENV_IDS)}")
    return env_id.split("/", 1)[1].rsplit("-v", 1)[0]


def env_class(env_id: str) -> type:
    """The environment class registered as ``env_id`` (one of :data:`ENV_IDS`); its class
    attributes ``ACTION_MODES`` and ``DEFAULT_ACTION_SCALE`` describe its actions."""
    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env {env_id!r}; registered: {', '.join(ENV_IDS)}")
    from importlib import import_module

    module, name = ENV_IDS[env_id][0].split(":")
    return getattr(import_module(module), name)


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # pragma: no cover - the plant layer works without Gymnasium
        return
    for env_id, (entry_point, vector_entry_point, steps, kwargs) in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point,
                     max_episode_steps=steps, kwargs=dict(kwargs))


_register()
