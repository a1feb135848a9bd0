"""The public description of a task: what each observation entry is, what an action means.

Controllers, agents and tools read a :class:`TaskSpec` (``env.unwrapped.task_spec``, or
``get_attr("task_spec")`` on a vector env) instead of an env's private attributes and
hand-written indices: ``spec.observation.value(obs, "psi1_dot")`` is the physical value
behind an observation entry, whatever its index and scale.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: every observation entry is clipped to [-OBS_BOUND, OBS_BOUND] (NaN -> 0)
OBS_BOUND = 100.0
#: the disk tasks' ``observation_frame`` choices: the ground frame, or the disk's heading
#: frame (the planar vectors rotated by -phi)
OBSERVATION_FRAMES = ("world", "heading")


def check_observation_frame(observation_frame: str) -> str:
    """``observation_frame`` if it is one of :data:`OBSERVATION_FRAMES` (the envs' and the
    controllers' check); ValueError naming them."""
    if observation_frame not in OBSERVATION_FRAMES:
        raise ValueError(f"unknown observation_frame {observation_frame!r}; allowed: "
                         f"{', '.join(map(repr, OBSERVATION_FRAMES))}")
    return observation_frame


@dataclass(frozen=True)
class ObservationEntry:
    """One entry of an observation: ``obs[i] = value / scale`` (clipped to the env's bound).

    Attributes
    ----------
    name : str
        The quantity, in the dissertation's terms (e.g. ``"theta - pi/2"``, ``"psi1_dot"``).
    unit : str
        Unit of the physical value (``""`` for a ratio, sine or cosine).
    scale : float
        Divisor of the physical value in the observation.
    """

    name: str
    unit: str = ""
    scale: float = 1.0


@dataclass(frozen=True)
class ObservationLayout:
    """An observation's entries in order, looked up by name.

    ``layout.index("psi1_dot")`` is the entry's index, ``layout.value(obs, "psi1_dot")`` its
    physical value (entry times scale) in one observation or a batch, ``layout.span(first,
    last)`` the slice of consecutive entries from ``first`` to ``last``.  ``planar`` holds the
    first index of each pair of entries that is a vector in the ground plane (x, y): the disk
    tasks rotate these into the heading frame with ``observation_frame="heading"``, and
    :meth:`to_world` rotates them back.
    """

    entries: tuple[ObservationEntry, ...]
    planar: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "_where", {e.name: i for i, e in enumerate(self.entries)})

    def __len__(self) -> int:
        return len(self.entries)

    @property
    def names(self) -> tuple[str, ...]:
        """The entries' names, in order."""
        return tuple(e.name for e in self.entries)

    @property
    def scales(self) -> np.ndarray:
        """The entries' scales, in order."""
        return np.array([e.scale for e in self.entries])

    def index(self, name: str) -> int:
        """The index of entry ``name``; ValueError naming the entries."""
        try:
            return self._where[name]
        except KeyError:
            raise ValueError(f"the observation has no entry {name!r}; its entries: "
                             f"{', '.join(self.names)}") from None

    def span(self, first: str, last: str) -> slice:
        """The slice of the entries from ``first`` to ``last`` (inclusive)."""
        return slice(self.index(first), self.index(last) + 1)

    def value(self, obs, name: str):
        """The physical value of entry ``name`` in ``obs`` (one observation or a batch)."""
        i = self.index(name)
        return np.asarray(obs, dtype=np.float64)[..., i] * self.entries[i].scale

    def values(self, obs, first: str, last: str) -> np.ndarray:
        """The physical values of the entries from ``first`` to ``last``."""
        span = self.span(first, last)
        return np.asarray(obs, dtype=np.float64)[..., span] * self.scales[span]

    def to_world(self, obs) -> np.ndarray:
        """A copy of disk observations (one, or a batch) made with
        ``observation_frame="heading"``, with the :attr:`planar` vectors rotated back to the
        ground frame by phi (from the ``sin(phi)``, ``cos(phi)`` entries)."""
        out = np.array(obs, dtype=np.float64)
        s, c = out[..., self.index("sin(phi)")], out[..., self.index("cos(phi)")]
        for i in self.planar:
            x, y = out[..., i].copy(), out[..., i + 1].copy()
            out[..., i] = c * x - s * y
            out[..., i + 1] = s * x + c * y
        return out

    def table(self) -> str:
        """The entries as a Markdown table (index, name, unit, scale)."""
        rows = ["| idx | entry | unit | scale |", "|---|---|---|---|"]
        rows += [f"| {i} | {e.name} | {e.unit} | {e.scale:g} |"
                 for i, e in enumerate(self.entries)]
        return "\n".join(rows)


@dataclass(frozen=True)
class TaskSpec:
    """What a controller needs to know of an environment's task.

    Attributes
    ----------
    env_id : str
        The registered id (the class name for an env not made with ``gym.make``).
    observation : ObservationLayout
        The observation's entries: names, units, scales.
    action : tuple of str
        The physical quantity each action component drives in the env's action mode.
    action_mode : str
        The env's action mode.
    action_scale : ndarray
        The physical value of action +1 per component.
    dt : float
        The control interval (s).
    limits : object
        The actuator limits (``DiskLimits``, ``CraneLimits`` or None: unbounded).
    parameters : dict
        The task's further parameters by name (e.g. ``max_tracking_error``, ``t_f``,
        ``target``, ``task``).
    """

    env_id: str
    observation: ObservationLayout
    action: tuple[str, ...]
    action_mode: str
    action_scale: np.ndarray
    dt: float
    limits: Any
    parameters: dict[str, Any]

    def __getitem__(self, name: str) -> Any:
        """A task parameter; ValueError naming the ones there are."""
        try:
            return self.parameters[name]
        except KeyError:
            raise ValueError(f"{self.env_id} has no task parameter {name!r}; it has: "
                             f"{', '.join(self.parameters)}") from None


def disk_observation(omega_scale: float) -> ObservationLayout:
    """Entries 0-12 of both disk tasks (the plant's state; ``omega_scale``: the rotor-rate
    scale, the rotor-speed limit or 1000 rad/s without limits)."""
    E = ObservationEntry
    return ObservationLayout((
        E("theta - pi/2", "rad"), E("theta_dot", "rad/s"), E("sin(phi)"), E("cos(phi)"),
        E("phi_dot", "rad/s"), E("psi1_dot", "rad/s", 10.0), E("sin(alpha1)"),
        E("cos(alpha1)"), E("sin(alpha2)"), E("cos(alpha2)"),
        E("alpha1_dot", "rad/s", omega_scale), E("alpha2_dot", "rad/s", omega_scale),
        E("u3", "rad/s^2", 10.0)))


def track_observation(omega_scale: float) -> ObservationLayout:
    """DiskTrack-v0's observation: the plant's state, then the errors of the contact point
    against the reference and the reference's velocity, acceleration and jerk (the planar
    vectors, entries 13-24)."""
    return ObservationLayout((*disk_observation(omega_scale).entries, *_tracking_entries()),
                             planar=tuple(range(13, 25, 2)))


def _tracking_entries() -> tuple[ObservationEntry, ...]:
    """The entries of tracking a reference (DiskTrack's 13-24)."""
    E = ObservationEntry
    task = [E(f"{quantity}_{axis} error", unit) for quantity, unit in
            (("x_c", "m"), ("v_c", "m/s"), ("a_c", "m/s^2")) for axis in "xy"]
    task += [E(f"reference {quantity}_{axis}", unit) for quantity, unit in
             (("v", "m/s"), ("a", "m/s^2"), ("j", "m/s^3")) for axis in "xy"]
    return tuple(task)


def point_to_point_observation(omega_scale: float, t_f: float,
                               guided: bool = False) -> ObservationLayout:
    """DiskPointToPoint-v0's observation: the plant's state, then P2 - r_c, the final
    velocity and acceleration minus the contact point's, and the time left over t_f; with
    ``guided``, then the entries of tracking the episode's plan, named as DiskTrack's
    (:func:`track_observation`: the plan is the reference)."""
    E = ObservationEntry
    return ObservationLayout((
        *disk_observation(omega_scale).entries, E("P2_x - x_c", "m"), E("P2_y - y_c", "m"),
        E("final v_x - v_c,x", "m/s"), E("final v_y - v_c,y", "m/s"),
        E("final a_x - a_c,x", "m/s^2"), E("final a_y - a_c,y", "m/s^2"),
        E("t_f - t", "s", t_f), *(_tracking_entries() if guided else ())),
        planar=(13, 15, 17, *(range(20, 32, 2) if guided else ())))


def crane_observation(x_f: float, gamma1: float, gamma2: float, v_scale,
                      t_f: float) -> ObservationLayout:
    """CraneTransport-v0's observation (scales: the task's x_f and swing bounds of (6.24),
    the action scale of (v1, v2), the horizon)."""
    E = ObservationEntry
    return ObservationLayout((
        E("x - x_f", "m", x_f), E("x_dot", "m/s", 2.0), E("theta", "rad"),
        E("theta_dot", "rad/s"), E("alpha", "rad", gamma1), E("alpha_dot", "rad/s", gamma2),
        E("v1", "m/s^2", float(v_scale[0])), E("v2", "rad/s^2", float(v_scale[1])),
        E("t_f - t", "s", t_f)))
