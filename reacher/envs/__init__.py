"""The reacher environments of thesis 5.1: the planar arm (kinematics, renderers, Gymnasium and
batched environments) and the DART-simulated one. Their Gymnasium ids live in :mod:`reacher.registry`."""

from reacher.envs.dart import DartReacherEnv
from reacher.envs.planar import PlanarReacherEnv, PlanarReacherVecEnv

__all__ = ["DartReacherEnv", "PlanarReacherEnv", "PlanarReacherVecEnv"]
