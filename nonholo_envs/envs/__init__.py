"""Gymnasium environments of nonholo-envs (registered on ``import nonholo_envs``)."""

from nonholo_envs.envs.crane import CraneLimits, CraneTask, CraneTransportEnv
from nonholo_envs.envs.disk import DiskLimits, DiskPointToPointEnv, DiskTrackEnv

__all__ = [
    "CraneLimits",
    "CraneTask",
    "CraneTransportEnv",
    "DiskLimits",
    "DiskPointToPointEnv",
    "DiskTrackEnv",
]
