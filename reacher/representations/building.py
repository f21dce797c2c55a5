"""Building, saving and loading every learned representation: thesis 6.2's state models
(:mod:`~reacher.representations.models`) and 6.3's pixel-only ones
(:mod:`~reacher.representations.pixel_models`); and a table of a model's layers."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
from torch import nn

from reacher.learning.checkpoints import load_checkpoint, save_checkpoint
from reacher.profiles import StateModelConfig
from reacher.representations.models import MODEL_KINDS, STATE_DIM, ForwardModel, InternalModel, StateAutoencoder
from reacher.representations.pixel_models import (
    PIXEL_MODEL_KINDS, PixelAutoencoder, PixelForwardModel, PixelInverseModel, VariationalAutoencoder,
)

if TYPE_CHECKING:
    import pandas as pd

ALL_MODEL_KINDS = MODEL_KINDS + PIXEL_MODEL_KINDS


def build_state_model(kind: str, config: StateModelConfig = StateModelConfig(), mean_removal: bool = False,
                      mean_frame: Any = None, channels: int = 1, teacher: nn.Module | None = None) -> nn.Module:
    """A fresh model of ``kind`` (:data:`ALL_MODEL_KINDS`). ``mean_removal`` applies to the
    autoencoders, ``channels`` (1 grey, 3 colour) to the pixel-only models, ``teacher`` (a
    trained :class:`PixelAutoencoder`) to the pixel forward model, which needs one."""
    if kind not in ALL_MODEL_KINDS:
        raise ValueError(f"unknown state model {kind!r}; expected one of {ALL_MODEL_KINDS}")
    if mean_removal and kind not in ("autoencoder", "pixel_autoencoder", "vae"):
        raise ValueError(f"mean_removal=True applies to the autoencoders, not to the {kind} model")
    if channels not in (1, 3):
        raise ValueError(f"channels={channels!r}; expected 1 (grey) or 3 (colour)")
    if channels != 1 and kind in MODEL_KINDS:
        raise ValueError(f"the {kind} model of thesis 6.2 reads grey planar frames (channels=1), "
                         f"not channels={channels}")
    if (kind == "pixel_forward") != (teacher is not None):
        raise ValueError(f"a teacher autoencoder is for the pixel_forward model only, and that model needs one "
                         f"(kind={kind!r}, teacher={'given' if teacher is not None else 'none'})")
    if kind == "autoencoder":
        return StateAutoencoder(config, mean_removal, mean_frame)
    if kind == "internal":
        return InternalModel(config)
    if kind == "forward":
        return ForwardModel(config)
    if kind == "pixel_autoencoder":
        return PixelAutoencoder(config, mean_removal, mean_frame, channels)
    if kind == "vae":
        return VariationalAutoencoder(config, mean_removal, mean_frame, channels)
    if kind == "pixel_inverse":
        return PixelInverseModel(config, channels)
    if not isinstance(teacher, PixelAutoencoder) or isinstance(teacher, VariationalAutoencoder):
        raise ValueError(f"the pixel forward model's teacher must be a PixelAutoencoder, not {type(teacher).__name__}")
    return PixelForwardModel(teacher, config)


def _rebuild(kind: str, config: StateModelConfig, kwargs: dict[str, Any]) -> nn.Module:
    kwargs = dict(kwargs)
    if "teacher" in kwargs:
        teacher = kwargs.pop("teacher")
        kwargs["teacher"] = _rebuild(teacher["kind"], teacher["config"],
                                     {k: v for k, v in teacher.items() if k not in ("kind", "config")})
    return build_state_model(kind, config, **kwargs)


def save_state_model(model: nn.Module, path: Any) -> None:
    """Write the model whole (its kind, config, what else rebuilds it, and its weights) through a
    temporary file and a rename."""
    save_checkpoint(Path(path), {"kind": model.kind, "config": model.config, "build": model.build_kwargs(),
                                 "state_dict": model.state_dict()})


def load_state_model(path: Any, device: str | torch.device = "cpu") -> nn.Module:
    """A model written by :func:`save_state_model`, in eval mode on ``device``."""
    saved = load_checkpoint(Path(path))
    if saved is None:
        raise FileNotFoundError(f"no state model at {path}; its pretraining run writes it")
    # files written before "build" existed name only mean_removal (the 6.2 models)
    kwargs = saved["build"] if "build" in saved else ({"mean_removal": True} if saved.get("mean_removal") else {})
    model = _rebuild(saved["kind"], saved["config"], kwargs)
    model.load_state_dict(saved["state_dict"])
    return model.to(device).eval()


def architecture_table(model: nn.Module, batch: int = 2) -> pd.DataFrame:
    """Every layer of ``model`` in the order a training step calls it (its ``losses`` on a dummy
    batch): name, type, output shape (without the batch) and parameters. A pixel forward model's
    frozen teacher is one row."""
    import pandas as pd

    rows: list[dict[str, Any]] = []

    def record(name: str, module: nn.Module) -> Any:
        def hook(_: nn.Module, inputs: Any, output: Any) -> None:
            rows.append({"layer": name, "type": type(module).__name__,
                         "output shape": tuple(output.shape[1:]) if isinstance(output, torch.Tensor) else "",
                         "parameters": sum(p.numel() for p in module.parameters())})
        return hook

    teacher = getattr(model, "teacher", None)
    inside_teacher = {id(m) for m in teacher.modules()} if teacher is not None else set()
    hooks = [module.register_forward_hook(record(name, module)) for name, module in model.named_modules()
             if id(module) not in inside_teacher and not list(module.children())]  # leaves only
    if teacher is not None:  # one row; its encode() never calls its forward(), so hook the layer its code leaves
        hooks.append(teacher.to_code.register_forward_hook(record("teacher (frozen)", teacher)))
    channels = getattr(model, "channels", 1)
    frames = torch.zeros(batch, 64, 64, channels, dtype=torch.uint8)
    dummy = {"frames": frames, "next_frames": frames, "states": torch.zeros(batch, STATE_DIM),
             "actions": torch.zeros(batch, 2), "next_states": torch.zeros(batch, STATE_DIM)}
    try:
        with torch.no_grad():
            model.losses(dummy)
    finally:
        for hook in hooks:
            hook.remove()
    table = pd.DataFrame(rows)
    total = sum(p.numel() for p in model.parameters())
    return pd.concat([table, pd.DataFrame([{"layer": "total", "type": "", "output shape": "", "parameters": total}])],
                     ignore_index=True)
