"""Protocol numbers, one place for all of them: the ``smoke``, ``quick`` and ``full`` profiles.

``full`` is the thesis' protocol, ``quick`` the largest run that a 2-core laptop finishes in hours
while the effect still shows, ``smoke`` checks that everything runs in seconds. A notebook asks for
a profile by name and may override any single number of it::

    cfg = get_profile("quick", reference_episodes=100)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Profile:
    """Every number of one protocol. Field docs say where the number comes from."""

    name: str
    seed: int
    """Base seed; run ``i`` of an experiment uses ``seed + i``."""

    # Notebook 01 (thesis 5.1): reference policies and throughput.
    reference_episodes: int
    """Episodes per reference policy (random, best constant action, Jacobian controller)."""
    constant_action_grid: int
    """Grid points per action dimension in the search for the best constant action."""
    constant_action_episodes: int
    """Episodes per grid point in that search (the winner is then re-evaluated on fresh seeds)."""
    throughput_seconds: float
    """Wall time each throughput measurement runs for."""
    throughput_batch: int
    """Number of arms in the batched environment when its throughput is measured."""
    renderer_agreement_states: int
    """Random states on which the matplotlib and the fast renderer are compared."""
    dart_reference_episodes: int
    """Episodes per reference policy on the Dart reacher (one DART world, so slower)."""


PROFILES: dict[str, Profile] = {
    "smoke": Profile(
        name="smoke",
        seed=0,
        reference_episodes=20,
        constant_action_grid=5,
        constant_action_episodes=8,
        throughput_seconds=0.2,
        throughput_batch=256,
        renderer_agreement_states=20,
        dart_reference_episodes=4,
    ),
    "quick": Profile(
        name="quick",
        seed=0,
        reference_episodes=500,
        constant_action_grid=21,
        constant_action_episodes=100,
        throughput_seconds=2.0,
        throughput_batch=4096,
        renderer_agreement_states=300,
        dart_reference_episodes=200,
    ),
    "full": Profile(
        name="full",
        seed=0,
        reference_episodes=1000,
        constant_action_grid=41,
        constant_action_episodes=200,
        throughput_seconds=5.0,
        throughput_batch=4096,
        renderer_agreement_states=1000,
        dart_reference_episodes=1000,
    ),
}


def get_profile(name: str, **overrides: Any) -> Profile:
    """The profile ``name`` with single numbers replaced; ``None`` overrides are ignored.

    Raises ``ValueError`` naming the allowed profiles or fields, or the expected type.
    """
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; expected one of {sorted(PROFILES)}")
    profile = PROFILES[name]
    fields = {f.name: f for f in dataclasses.fields(Profile) if f.name != "name"}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if value is None:
            continue
        if key not in fields:
            raise ValueError(f"unknown profile parameter {key!r}; expected one of {sorted(fields)}")
        expected = type(getattr(profile, key))
        # bool is an int in Python; refuse it where a number is meant, and accept ints for floats.
        ok = isinstance(value, expected) and not (isinstance(value, bool) and expected is not bool)
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise ValueError(f"profile parameter {key}={value!r} must be of type {expected.__name__}")
        if expected in (int, float) and value <= 0 and key != "seed":
            raise ValueError(f"profile parameter {key}={value!r} must be positive")
        changes[key] = value
    return dataclasses.replace(profile, **changes)
