"""The reacher environments of thesis 5.1, registered with Gymnasium on ``import reacher``."""

from reacher.envs.dart import DartReacherEnv
from reacher.envs.planar import PlanarReacherEnv, PlanarReacherVecEnv

__all__ = ["DartReacherEnv", "PlanarReacherEnv", "PlanarReacherVecEnv", "register_environments"]


def register_environments() -> None:
    """Register ``reacher/PlanarReacher-v0``, ``reacher/PixelPlanarReacher-v0`` (the same observing
    its 64×64 grey frames only: thesis 6.3's end-to-end learning), ``reacher/DartReacher-v0`` and
    ``reacher/EncodedPlanarReacher-v0`` (the planar one seen through a state model of
    :mod:`reacher.representations`, imported only when made) (idempotent)."""
    import gymnasium

    if "reacher/PlanarReacher-v0" not in gymnasium.registry:
        gymnasium.register(
            id="reacher/PlanarReacher-v0",
            entry_point="reacher.envs.planar:PlanarReacherEnv",
            vector_entry_point="reacher.envs.planar:PlanarReacherVecEnv",
        )
    if "reacher/PixelPlanarReacher-v0" not in gymnasium.registry:
        gymnasium.register(
            id="reacher/PixelPlanarReacher-v0",
            entry_point="reacher.envs.planar:PlanarReacherEnv",
            vector_entry_point="reacher.envs.planar:PlanarReacherVecEnv",
            kwargs={"observation": "pixels"},
        )
    if "reacher/DartReacher-v0" not in gymnasium.registry:
        gymnasium.register(id="reacher/DartReacher-v0", entry_point="reacher.envs.dart:DartReacherEnv")
    if "reacher/EncodedPlanarReacher-v0" not in gymnasium.registry:
        gymnasium.register(
            id="reacher/EncodedPlanarReacher-v0",
            entry_point="reacher.representations.encoded:make_encoded_reacher",
            vector_entry_point="reacher.representations.encoded:make_encoded_reacher_vec",
        )
