import pytest

from reacher.device import resolve_device
from reacher.profiles import PROFILES, get_profile


def test_profiles_grow_from_smoke_to_full():
    smoke, quick, full = (PROFILES[n] for n in ("smoke", "quick", "full"))
    assert smoke.reference_episodes < quick.reference_episodes <= full.reference_episodes
    assert smoke.constant_action_grid < quick.constant_action_grid <= full.constant_action_grid


def test_beyond_the_thesis_rows_have_the_thesis_algorithms_budget_where_they_are_compared():
    """TD3 and SAC beside our DDPG at the same budget at quick and full (smoke only checks that they run)."""
    for name in ("quick", "full"):
        assert PROFILES[name].sb3_steps == PROFILES[name].physical_steps, name


def test_override_replaces_one_number():
    profile = get_profile("quick", reference_episodes=7, seed=None)
    assert profile.reference_episodes == 7 and profile.seed == PROFILES["quick"].seed
    assert get_profile("smoke", throughput_seconds=1).throughput_seconds == 1.0


@pytest.mark.parametrize("name, overrides, message", [
    ("medium", {}, r"unknown profile 'medium'; expected one of \['full', 'quick', 'smoke'\]"),
    ("quick", {"episodes": 3}, "unknown profile parameter 'episodes'; expected one of"),
    ("quick", {"reference_episodes": "many"}, "reference_episodes='many' must be of type int"),
    ("quick", {"reference_episodes": True}, "must be of type int"),
    ("quick", {"reference_episodes": 0}, "must be positive"),
])
def test_bad_profile_or_override_is_a_clear_error(name, overrides, message):
    with pytest.raises(ValueError, match=message):
        get_profile(name, **overrides)


def test_device_resolution():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type in ("cpu", "cuda")
    with pytest.raises(ValueError, match="not a torch device"):
        resolve_device("gpu0")


def test_set_reads_json_else_text_and_names_a_value_that_is_not_json_where_text_is_no_setting():
    from reacher.profiles import parse_settings, profile_forms

    quick = get_profile("quick")
    assert parse_settings(["physical_runs=5", "unasked_core_hours=2.5", 'parallel_schedule="lockstep"',
                           "parallel_schedule=processes", "device=cuda"], profile_forms(quick)) == {
        "physical_runs": 5, "unasked_core_hours": 2.5, "parallel_schedule": "processes", "device": "cuda"}
    with pytest.raises(ValueError, match=r"--set reference_episodes=many: 'many' is not JSON .*reference_episodes "
                                         r"takes no text; expected JSON of type int, e.g. --set reference_episodes="):
        parse_settings(["reference_episodes=many"], profile_forms(quick))
    with pytest.raises(ValueError, match="expected NAME=VALUE"):
        parse_settings(["reference_episodes"])


def test_profile_settings_read_back_through_parse_settings_to_the_same_profile():
    import shlex

    from reacher.profiles import parse_settings, profile_forms, profile_settings

    assert profile_settings(get_profile("full")) == []
    changed = get_profile("full", parallel_schedule="processes", physical_runs=7, unasked_core_hours=0.5,
                          ladder_steps=(10, 20, 30))
    items = profile_settings(changed)
    assert len(items) == 4 and "'ladder_steps=[10,20,30]'" in items
    line = shlex.split(" ".join(items))  # what a shell hands the command line
    assert get_profile("full", **parse_settings(line, profile_forms(changed))) == changed
    assert not any(item.startswith("unasked") for item in profile_settings(changed, frozenset({"unasked_core_hours"})))


def test_the_notebook_command_lines_json_forms_cover_every_parameter_that_takes_no_text():
    from reacher.reporting.notebooks import NOT_TEXT, PARAMETER_FORMS

    assert set(NOT_TEXT) == {"overrides"} | {name for name, (_, valid) in PARAMETER_FORMS.items() if not valid("x")}
