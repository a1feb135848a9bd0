"""nonholo-envs: Gymnasium environments for the nonholonomic systems of the dissertation
"Control of the motion of nonholonomic systems" (disk-rod-rotors, articulated crane)."""

__version__ = "0.1.0"
