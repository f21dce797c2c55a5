"""The three DDPG variants of the thesis (3.3.4, 5.3); beyond it, for learning from pixels, the
baseline with random-shift image augmentation (DrQ) and the shared-encoder DDPG (DrQ-v2's recipe)."""

from reacher.learning.algorithms.async_ddpg import AsyncDDPG
from reacher.learning.algorithms.ddpg import DDPG
from reacher.learning.algorithms.distributed_ddpg import DistributedDDPG
from reacher.learning.algorithms.drq_ddpg import DrQDDPG
from reacher.learning.algorithms.shared_encoder_ddpg import SharedEncoderDDPG
from reacher.learning.algorithms.vectorised_ddpg import VectorisedDDPG

ALGORITHMS = {"ddpg": DDPG, "distributed_ddpg": DistributedDDPG, "async_ddpg": AsyncDDPG, "drq_ddpg": DrQDDPG,
              "shared_encoder_ddpg": SharedEncoderDDPG,
              "vectorised_ddpg": VectorisedDDPG}
THESIS_ALGORITHMS = tuple(name for name, algorithm in ALGORITHMS.items() if algorithm.in_thesis)
PARALLEL_ALGORITHMS = tuple(name for name, algorithm in ALGORITHMS.items() if algorithm.parallel)

__all__ = ["ALGORITHMS", "PARALLEL_ALGORITHMS", "THESIS_ALGORITHMS", "AsyncDDPG", "DDPG", "DistributedDDPG", "DrQDDPG",
           "SharedEncoderDDPG", "VectorisedDDPG"]
