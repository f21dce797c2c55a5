"""reacher: Lötzsch (2017), deep RL for the continuous control of a robotic arm, reproduced.

Importing the package registers its Gymnasium environments.
"""

from reacher.envs import DartReacherEnv, PlanarReacherEnv, PlanarReacherVecEnv, register_environments
from reacher.parallel import AsyncEnvironment
from reacher.remote import RemoteEnv

register_environments()

__all__ = ["AsyncEnvironment", "DartReacherEnv", "PlanarReacherEnv", "PlanarReacherVecEnv", "RemoteEnv"]
