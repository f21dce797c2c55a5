"""The three DDPG variants of the thesis (3.3.4, 5.3), and the baseline with random-shift image
augmentation (DrQ) for learning from pixels."""

from reacher.algorithms.async_ddpg import AsyncDDPG
from reacher.algorithms.ddpg import DDPG
from reacher.algorithms.distributed_ddpg import DistributedDDPG
from reacher.algorithms.drq_ddpg import DrQDDPG

ALGORITHMS = {"ddpg": DDPG, "distributed_ddpg": DistributedDDPG, "async_ddpg": AsyncDDPG, "drq_ddpg": DrQDDPG}

__all__ = ["ALGORITHMS", "AsyncDDPG", "DDPG", "DistributedDDPG", "DrQDDPG"]
