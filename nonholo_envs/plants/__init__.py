"""Plant dynamics of the dissertation, with no Gymnasium dependency.

>>> from nonholo_envs.plants import DiskRodRotors, DiskParams, Crane, CraneParams
"""

from nonholo_envs.plants.crane import Crane, CraneParams
from nonholo_envs.plants.disk import DiskParams, DiskRodRotors

__all__ = ["Crane", "CraneParams", "DiskParams", "DiskRodRotors"]
