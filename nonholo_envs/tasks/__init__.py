"""Tasks: each environment's observation, reward, success and termination, written once.

The layer between the plants with their inverse-dynamics layers (below) and the Gymnasium
environments (above): :mod:`~nonholo_envs.tasks.disk` (DiskTrack-v0, DiskPointToPoint-v0)
and :mod:`~nonholo_envs.tasks.crane` (CraneTransport-v0) hold compiled functions of a state
and the task's parameters that the single and the batched envs both call, and
:class:`TaskSpec` is the public description of a task (observation entries with names, units
and scales; action meaning and scale; limits; dt) that controllers read.
"""

from nonholo_envs.tasks.spec import OBS_BOUND, ObservationEntry, ObservationLayout, TaskSpec

__all__ = ["OBS_BOUND", "ObservationEntry", "ObservationLayout", "TaskSpec"]
