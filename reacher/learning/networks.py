"""Actor and critic of docs/design.md §3 (Lillicrap et al. 2015, whose structure the thesis reused).

Actor: state → 400 → 300 → action (ReLU; tanh out, linear, or linear with inverting gradients:
``Hyperparameters.actor_output``). Critic: state → 400, the action joins at the
300-unit layer, → 1. Hidden layers keep PyTorch's default initialisation, which is Lillicrap's
U(±1/√fan_in); the final layers are drawn from U(±3·10⁻³). Sizes come from
:class:`reacher.profiles.Hyperparameters`.

From pixels (thesis 6.3, end to end) two convolutional layers replace the state input of both
actor and critic (:class:`ConvFront`, sizes ``Hyperparameters.conv_layers``);
:func:`actor_and_critic` builds the pair an observation space asks for. Beyond the thesis, the
pixel learner's parts (:class:`Trunk`, :class:`ActorHead`, :class:`CriticHead`) sit on one
shared front (:class:`reacher.learning.algorithms.SharedEncoderDDPG`).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import torch
from gymnasium import spaces
from torch import nn

from reacher.profiles import CHOICES, Hyperparameters

FINAL_LAYER_INIT = 3e-3


def _final_layer(inputs: int, outputs: int) -> nn.Linear:
    layer = nn.Linear(inputs, outputs)
    nn.init.uniform_(layer.weight, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    nn.init.uniform_(layer.bias, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    return layer


def scaled_frames(frames: torch.Tensor) -> torch.Tensor:
    """Frames (N, H, W, C) on the 0–255 scale, uint8 or float → float32 (N, C, H, W) in [0, 1]."""
    return frames.permute(0, 3, 1, 2).to(torch.float32) * (1.0 / 255.0)


def conv_stack(channels: int, side: int,
               layers: Sequence[tuple[int, int, int]]) -> tuple[nn.Sequential, tuple[int, int, int]]:
    """Convolutions ``layers`` = ((filters, kernel, stride), ...) on (N, ``channels``, ``side``, ``side``),
    each with 'same' padding (kernel // 2) and a ReLU, then a flatten; and the shape (C, S, S) of the last maps.
    (Modules in that order: saved state_dicts name them ``0``, ``2``, ….)"""
    modules: list[nn.Module] = []
    for filters, kernel, stride in layers:
        modules += [nn.Conv2d(channels, filters, kernel, stride, kernel // 2), nn.ReLU()]
        channels = filters
        side = (side + 2 * (kernel // 2) - kernel) // stride + 1
    return nn.Sequential(*modules, nn.Flatten()), (channels, side, side)


class ConvFront(nn.Module):
    """Frames on the 0–255 scale, (N, H, W, C) or one (H, W, C), uint8 or float → features
    (N, features) or (features,): convolutions ``layers`` = ((filters, kernel, stride), ...) with
    ReLU and 'same' padding (kernel // 2), then a flatten. The frames are scaled to x/255, or to
    x/255 − 0.5 with ``centred``."""

    def __init__(self, frame_shape: Sequence[int], layers: Sequence[tuple[int, int, int]] = Hyperparameters.conv_layers,
                 centred: bool = False) -> None:
        super().__init__()
        side, _, channels = frame_shape
        self.net, self.maps = conv_stack(channels, side, layers)
        self.features = math.prod(self.maps)
        self.offset = 0.5 if centred else 0.0

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        single = frames.dim() == 3
        x = scaled_frames(frames.unsqueeze(0) if single else frames)
        if self.offset:
            x = x - self.offset
        # One layout whatever came in: with one channel, a uint8 and a float frame give strides that
        # differ in the size-1 dimension only, yet oneDNN takes another convolution kernel for each (on
        # AVX-512, results 2e-10 apart that Adam grew to 6e-4 in 300 steps of the lockstep test). Channels
        # last, the frames' own layout: a forward and backward pass 2.3–2.8 times faster than channels first
        # on this CPU (bench/bench_pixel_learner.py).
        features = self.net(x.clone(memory_format=torch.channels_last))
        return features[0] if single else features


class KeypointFront(ConvFront):
    """:class:`ConvFront` whose feature maps end in a spatial soft-argmax (Levine et al. 2016,
    "End-to-end training of deep visuomotor policies"): each channel's softmax over its map, and
    the expected (x, y) under it in [-1, 1], so features (N, 2 × channels) are image coordinates,
    what a reaching task needs (where the gripper is, where the target is), and not the map's
    pixels. A learnt temperature, from ``temperature`` on, sharpens or softens the softmax."""

    def __init__(self, frame_shape: Sequence[int], layers: Sequence[tuple[int, int, int]],
                 centred: bool = False, temperature: float = 1.0) -> None:
        super().__init__(frame_shape, layers, centred)
        self.net = self.net[:-1]  # the maps, not flattened
        channels, side, _ = self.maps
        ys, xs = torch.meshgrid(torch.linspace(-1, 1, side), torch.linspace(-1, 1, side), indexing="ij")
        self.register_buffer("grid", torch.stack([xs.flatten(), ys.flatten()], dim=1))
        self.log_temperature = nn.Parameter(torch.tensor(math.log(temperature)))
        self.features = 2 * channels

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        single = frames.dim() == 3
        maps = super().forward(frames.unsqueeze(0) if single else frames)
        attention = torch.softmax(maps.flatten(2) / self.log_temperature.exp(), dim=-1)  # (N, C, H·W)
        points = (attention @ self.grid).flatten(1)
        return points[0] if single else points


class FrameDecoder(nn.Module):
    """Features → the frame pooled to half its side, through one linear layer: the decoder of Finn
    et al. 2016's spatial autoencoder, which makes keypoints say where the things in a frame are
    (the arm's links, its gripper, the target), since a linear map of positions must redraw them."""

    def __init__(self, features: int, frame_shape: Sequence[int]) -> None:
        super().__init__()
        side, _, channels = frame_shape
        self.net = nn.Linear(features, channels * (side // 2) ** 2)

    @staticmethod
    def pooled(frames: torch.Tensor) -> torch.Tensor:
        """Frames (N, H, W, C) on the 0–255 scale → (N, C · H/2 · W/2) in [0, 1], what the decoder draws."""
        return nn.functional.avg_pool2d(scaled_frames(frames), 2).flatten(1)

    def loss(self, features: torch.Tensor, frames: torch.Tensor) -> torch.Tensor:
        """Mean squared error of the redrawn frames, per pixel."""
        return ((self.net(features) - self.pooled(frames)) ** 2).mean()


def conv_front(frame_shape: Sequence[int], hp: Hyperparameters) -> ConvFront:
    """The conv front ``hp`` describes (``hp.conv_output``: flattened maps, or keypoints)."""
    if hp.conv_output == "keypoints":
        return KeypointFront(frame_shape, hp.conv_layers, hp.centred_input, hp.keypoint_temperature)
    return ConvFront(frame_shape, hp.conv_layers, hp.centred_input)


class AngleFeatures(nn.Module):
    """The planar reacher's state (θ1/π, θ2/π, target x, target y) → (cos θ1, sin θ1, cos θ2, sin θ2,
    x, y): the same information without the jump from +1 to −1 where an angle wraps at ±π, across
    which a policy of the raw state can chatter forever."""

    features = 6

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        angles = states[..., :2] * math.pi
        return torch.cat([torch.cos(angles[..., :1]), torch.sin(angles[..., :1]), torch.cos(angles[..., 1:]),
                          torch.sin(angles[..., 1:]), states[..., 2:]], dim=-1)


class Trunk(nn.Module):
    """Features → Linear → ``size`` + LayerNorm + tanh (DrQ-v2's trunk); ``size=0``: the identity."""

    def __init__(self, features: int, size: int) -> None:
        super().__init__()
        self.net = nn.Sequential(nn.Linear(features, size), nn.LayerNorm(size), nn.Tanh()) if size else nn.Identity()
        self.features = size or features

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.net(features)


def _mlp(inputs: int, hidden: Sequence[int], outputs: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for units in hidden:
        layers += [nn.Linear(inputs, units), nn.ReLU()]
        inputs = units
    return nn.Sequential(*layers, _final_layer(inputs, outputs))


class ActorHead(nn.Module):
    """μ from encoder features: trunk → hidden layers → tanh, or linear with inverting gradients
    (``hp.actor_output``: ``"tanh"`` or ``"inverting"``)."""

    def __init__(self, features: int, action_dim: int, hp: Hyperparameters) -> None:
        super().__init__()
        if hp.actor_output not in ("tanh", "inverting"):
            raise ValueError(f"actor_output={hp.actor_output!r}; a pixel learner's head is 'tanh' or 'inverting'")
        self.trunk = Trunk(features, hp.trunk_features)
        self.body = _mlp(self.trunk.features, hp.actor_hidden, action_dim)
        self.output_kind = hp.actor_output

    def preactivation(self, features: torch.Tensor) -> torch.Tensor:
        return self.body(self.trunk(features))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        action = self.preactivation(features)
        return torch.tanh(action) if self.output_kind == "tanh" else InvertingGradients.apply(action)


class CriticHead(nn.Module):
    """Q from encoder features and an action: trunk, the action joined, hidden layers → 1;
    ``twins`` such critics side by side (their values stacked first)."""

    def __init__(self, features: int, action_dim: int, hp: Hyperparameters, twins: int = 1) -> None:
        super().__init__()
        self.trunk = Trunk(features, hp.trunk_features)
        self.qs = nn.ModuleList(_mlp(self.trunk.features + action_dim, hp.critic_hidden, 1) for _ in range(twins))

    def forward(self, features: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        joint = torch.cat([self.trunk(features), action], dim=-1)
        return torch.stack([q(joint).squeeze(-1) for q in self.qs])


class InvertingGradients(torch.autograd.Function):
    """Hausknecht & Stone 2016's bounded action gradients, for the action space [-1, 1]: the
    identity forward; backward, the gradient of each action component is scaled by the room left
    towards the bound that a descent step moves it to, (1 − a)/2 upwards and (a + 1)/2 downwards.
    It vanishes at the bound and changes sign beyond it, so the actor is pushed back inside
    instead of being squashed by a tanh whose gradient vanishes there."""

    @staticmethod
    def forward(ctx: Any, action: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(action)
        return action.clone()

    @staticmethod
    def backward(ctx: Any, gradient: torch.Tensor) -> torch.Tensor:
        (action,) = ctx.saved_tensors
        # a descent step moves the action by −gradient: upwards where the gradient is negative
        room = torch.where(gradient < 0, 1.0 - action, action + 1.0) * 0.5
        return gradient * room


class Actor(nn.Module):
    """μ(s): states (N, state_dim) → actions (N, action_dim), in [-1, 1] with ``output="tanh"``;
    with ``"linear"`` unbounded, and the environment clips them (keras-rl's Pendulum example);
    with ``"inverting"`` linear, its gradients bounded by :class:`InvertingGradients`.
    With ``front`` (a :class:`ConvFront`) the states are frames, and ``state_dim`` is ignored;
    ``trunk_features`` puts a :class:`Trunk` behind it. With ``detach_front`` the front is the
    critic's (beyond the thesis: one encoder, trained by the critic's loss only), and the actor reads
    its features detached and does not train it (:meth:`trained_parameters`)."""

    def __init__(self, state_dim: int, action_dim: int, hidden: Sequence[int] = (400, 300), output: str = "tanh",
                 front: ConvFront | None = None, trunk_features: int = 0, detach_front: bool = False) -> None:
        super().__init__()
        if output not in CHOICES["actor_output"]:
            raise ValueError(f"actor output={output!r}; expected one of {CHOICES['actor_output']}")
        self.output_kind = output
        self.front, self.detach_front = front, detach_front
        self.trunk = Trunk(front.features if front is not None else state_dim, trunk_features)
        layers: list[nn.Module] = []
        width = self.trunk.features
        for units in hidden:
            layers += [nn.Linear(width, units), nn.ReLU()]
            width = units
        self.body = nn.Sequential(*layers)
        self.output = _final_layer(width, action_dim)

    def trained_parameters(self) -> list[nn.Parameter]:
        """The parameters the actor's loss trains: all of them, the critic's shared front apart."""
        shared = {id(p) for p in self.front.parameters()} if self.detach_front and self.front is not None else set()
        return [p for p in self.parameters() if id(p) not in shared]

    def preactivation(self, state: torch.Tensor) -> torch.Tensor:
        """The output layer's values before its activation."""
        if self.front is not None:
            state = self.front(state).detach() if self.detach_front else self.front(state)
        return self.output(self.body(self.trunk(state)))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        action = self.preactivation(state)
        if self.output_kind == "tanh":
            return torch.tanh(action)
        return InvertingGradients.apply(action) if self.output_kind == "inverting" else action


class Critic(nn.Module):
    """Q(s, a): the action joins after the first hidden layer. ``output`` is the final layer,
    whose weights carry the thesis' L2 penalty. With ``front`` the states are frames (behind it a
    :class:`Trunk` of ``trunk_features``)."""

    def __init__(self, state_dim: int, action_dim: int, hidden: Sequence[int] = (400, 300),
                 front: ConvFront | None = None, trunk_features: int = 0) -> None:
        super().__init__()
        if len(hidden) != 2:
            raise ValueError(f"critic hidden={tuple(hidden)}; expected two sizes (state layer, joint layer)")
        self.front = front
        self.trunk = Trunk(front.features if front is not None else state_dim, trunk_features)
        self.state_layer = nn.Linear(self.trunk.features, hidden[0])
        self.joint_layer = nn.Linear(hidden[0] + action_dim, hidden[1])
        self.output = _final_layer(hidden[1], 1)

    def forward(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        if self.front is not None:
            state = self.front(state)
        hidden = torch.relu(self.state_layer(self.trunk(state)))
        hidden = torch.relu(self.joint_layer(torch.cat([hidden, action], dim=-1)))
        return self.output(hidden).squeeze(-1)


class EncodedActor(nn.Module):
    """A pixel learner's μ as a policy: frames → its encoder → :class:`ActorHead`."""

    def __init__(self, encoder: ConvFront, head: ActorHead) -> None:
        super().__init__()
        self.encoder, self.head = encoder, head

    def preactivation(self, frames: torch.Tensor) -> torch.Tensor:
        return self.head.preactivation(self.encoder(frames))

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        # the action the learner trained and acted with: a linear head's is clipped, not squashed
        action = self.preactivation(frames)
        return torch.tanh(action) if self.head.output_kind == "tanh" else action.clamp(-1.0, 1.0)


class EncodedCritic(nn.Module):
    """A pixel learner's Q on frames: the encoder → :class:`CriticHead`, the smaller of its twins."""

    def __init__(self, encoder: ConvFront, head: CriticHead) -> None:
        super().__init__()
        self.encoder, self.head = encoder, head

    def forward(self, frames: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(frames), action).min(dim=0).values


def is_frame_space(space: spaces.Space) -> bool:
    """Whether observations are frames: uint8 (H, W, C)."""
    return isinstance(space, spaces.Box) and space.dtype == np.uint8 and len(space.shape) == 3


def actor_and_critic(observation_space: spaces.Space, action_dim: int, hp: Hyperparameters) -> tuple[Actor, Critic]:
    """The actor and critic for ``observation_space``: on state vectors as in notebook 03, on
    frames with a :class:`ConvFront` of their own each (thesis 6.3: the conv layers replace the
    state input of both)."""
    if is_frame_space(observation_space):
        shape = observation_space.shape
        if hp.encoder == "shared":  # one front, trained by the critic; the actor reads it detached
            front = conv_front(shape, hp)
            return (Actor(0, action_dim, hp.actor_hidden, hp.actor_output, front, hp.trunk_features, detach_front=True),
                    Critic(0, action_dim, hp.critic_hidden, front, hp.trunk_features))
        return (Actor(0, action_dim, hp.actor_hidden, hp.actor_output, conv_front(shape, hp), hp.trunk_features),
                Critic(0, action_dim, hp.critic_hidden, conv_front(shape, hp), hp.trunk_features))
    if not (isinstance(observation_space, spaces.Box) and len(observation_space.shape) == 1):
        raise ValueError(f"observation space {observation_space}: expected state vectors (a 1-d Box) or uint8 frames "
                         f"(a Box of shape (H, W, C))")
    state_dim = observation_space.shape[0]
    return (Actor(state_dim, action_dim, hp.actor_hidden, hp.actor_output),
            Critic(state_dim, action_dim, hp.critic_hidden))


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """θ⁻ ← τθ + (1 − τ)θ⁻ for every parameter (one fused call)."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)


@torch.no_grad()
def copy_parameters(target: nn.Module, source: nn.Module) -> None:
    """θ' ← θ for every parameter (one fused call; a third of ``load_state_dict``'s cost)."""
    torch._foreach_copy_(list(target.parameters()), list(source.parameters()))


def to_action_space(action: Any, low: Any, high: Any) -> Any:
    """An action on the actor's scale [-1, 1] mapped linearly onto an environment's ``[low, high]``."""
    return low + (action + 1.0) * 0.5 * (high - low)
