"""Every number of a protocol, one place for each: the profiles (``smoke``, ``quick``, ``full``) and
the thesis' hyperparameters. ::

    cfg = get_profile("quick", reference_episodes=100)
    hp = get_hyperparameters(workers=4)

Pickled state models name ``reacher.profiles.StateModelConfig``: it stays importable from here.
"""

from reacher.profiles.hyperparameters import (
    ADDED_HYPERPARAMETERS, CHOICES, FINE_KEYPOINT_MAPS, HYPERPARAMETER_SOURCES, THESIS_HYPERPARAMETERS, Hyperparameters,
    PIXEL_LEARNER, PIXEL_LEARNER_SOURCES, VECTOR_LEARNER, VECTOR_LEARNER_SOURCES, VECTOR_PIXEL_LEARNER,
    StateModelConfig, checked_replace, get_hyperparameters, key_hyperparameters,
)
from reacher.profiles.profile import (
    LADDER_RUNGS, PROFILES, SCALES, Profile, as_profile, get_profile, parse_settings, profile_forms,
    profile_settings,
)

__all__ = ["ADDED_HYPERPARAMETERS", "CHOICES", "FINE_KEYPOINT_MAPS", "HYPERPARAMETER_SOURCES", "LADDER_RUNGS",
           "PIXEL_LEARNER", "PIXEL_LEARNER_SOURCES", "VECTOR_LEARNER", "VECTOR_LEARNER_SOURCES",
           "VECTOR_PIXEL_LEARNER", "PROFILES", "SCALES", "THESIS_HYPERPARAMETERS", "Hyperparameters", "Profile",
           "StateModelConfig", "as_profile", "checked_replace", "get_hyperparameters", "get_profile",
           "key_hyperparameters", "parse_settings", "profile_forms", "profile_settings"]
