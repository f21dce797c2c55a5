"""Learned state representations: a random-action memory of frames (with physical states, for
thesis 6.2), the models that learn from it — 6.2's state models, supervised by the physical
states, and 6.3's pixel-only ones — their pretraining, and the reacher observed through a frozen
model (``reacher/EncodedPlanarReacher-v0``)."""

from reacher.representations.building import (
    ALL_MODEL_KINDS, architecture_table, build_state_model, load_state_model, save_state_model,
)
from reacher.representations.memory import MemorySpec, RandomActionMemory
from reacher.representations.models import MODEL_KINDS, ForwardModel, InternalModel, StateAutoencoder
from reacher.representations.pixel_models import (
    PIXEL_MODEL_KINDS, PixelAutoencoder, PixelForwardModel, PixelInverseModel, VariationalAutoencoder,
)
from reacher.representations.pretraining import PretrainingResult, heldout_errors, predict, pretrain, state_errors

__all__ = ["ALL_MODEL_KINDS", "MODEL_KINDS", "PIXEL_MODEL_KINDS", "ForwardModel", "InternalModel", "MemorySpec",
           "PixelAutoencoder", "PixelForwardModel", "PixelInverseModel", "PretrainingResult", "RandomActionMemory",
           "StateAutoencoder", "VariationalAutoencoder", "architecture_table", "build_state_model", "heldout_errors",
           "load_state_model", "predict", "pretrain", "save_state_model", "state_errors"]
