"""The three DDPG variants of the thesis (3.3.4, 5.3)."""

from reacher.algorithms.async_ddpg import AsyncDDPG
from reacher.algorithms.ddpg import DDPG
from reacher.algorithms.distributed_ddpg import DistributedDDPG

ALGORITHMS = {"ddpg": DDPG, "distributed_ddpg": DistributedDDPG, "async_ddpg": AsyncDDPG}

__all__ = ["ALGORITHMS", "AsyncDDPG", "DDPG", "DistributedDDPG"]
