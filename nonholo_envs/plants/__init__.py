"""Plant dynamics of the dissertation, with no Gymnasium dependency.

>>> from nonholo_envs.plants import DiskRodRotors, DiskParams, Crane, CraneParams
"""

from nonholo_envs.plants._kernels import model_code
from nonholo_envs.plants.crane import SECTION_6_7_THETA, Crane, CraneParams, section_6_7_state
from nonholo_envs.plants.disk import (
    TABLE_5_1,
    DiskParams,
    DiskRodRotors,
    section_3_3_state,
    table_5_1,
)

__all__ = ["SECTION_6_7_THETA", "TABLE_5_1", "Crane", "CraneParams", "DiskParams",
           "DiskRodRotors", "model_code", "section_3_3_state", "section_6_7_state",
           "table_5_1"]
