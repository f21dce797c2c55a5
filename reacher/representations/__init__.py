"""Learned state representations of thesis 6.2: a random-action memory of frames and physical
states, the state models that learn from it, their pretraining, and the reacher observed through
a frozen model (``reacher/EncodedPlanarReacher-v0``)."""

from reacher.representations.memory import MemorySpec, RandomActionMemory
from reacher.representations.models import (
    MODEL_KINDS, ForwardModel, architecture_table, InternalModel, StateAutoencoder, build_state_model, load_state_model, save_state_model,
)
from reacher.representations.pretraining import PretrainingResult, heldout_errors, predict, pretrain, state_errors

__all__ = ["MODEL_KINDS", "ForwardModel", "architecture_table", "InternalModel", "MemorySpec", "PretrainingResult", "RandomActionMemory",
           "StateAutoencoder", "build_state_model", "heldout_errors", "load_state_model", "predict", "pretrain",
           "save_state_model", "state_errors"]
