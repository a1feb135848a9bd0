"""The integer codes the compiled layers share: action modes and step statuses.

They live below the environments and the tasks (both read them) and are not part of the
public API: an env's ``action_mode`` is a string, its ``info["termination"]`` a name.
"""

#: the disk's action modes: torque, (3.1) with u, (3.8) + (3.1) with nu
DISK_TORQUE, DISK_U, DISK_NU = 0, 1, 2
#: the crane's action modes: torque, (6.20) with v, (6.23) + (6.20) with delta
CRANE_TORQUE, CRANE_V, CRANE_DELTA = 0, 1, 2

#: step statuses; SUBSTEP_LIMIT: the state needs more than MAX_SUBSTEPS substeps (not stepped)
OK, SINGULAR_LAYER, FAILED, SUBSTEP_LIMIT = 0, 1, 2, 3
