"""What one notebook section shows: its experiments' records, at the notebook's profile or, where
that profile lacks some of them, at quick's, and whether the section's tables and figures are saved."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from reacher.experiments.records import RunRecord
from reacher.experiments.scheduler import run_experiments
from reacher.profiles import Profile, get_profile


@dataclass(frozen=True)
class Section:
    """The records of a notebook section (experiment name → its runs) at ``profile``, for a notebook
    at ``asked``: the same profile, or quick's where ``asked`` lacks runs (then nothing of the section
    is saved, so that quick's numbers never stand in ``asked``'s tables)."""

    records: dict[str, list[RunRecord]]
    profile: Profile
    asked: Profile

    @property
    def saves(self) -> bool:
        """Whether the section's tables and figures are saved: only at the notebook's own profile."""
        return self.profile is self.asked

    def banner(self, what: str) -> str:
        """"" at the notebook's profile; else the sentence saying that ``what`` is quick's and not saved."""
        if self.saves:
            return ""
        return (f"Not every run of this section exists at `{self.asked.name}` yet: {what} the `{self.profile.name}` "
                f"profile's, and nothing of it is saved at `{self.asked.name}`.")

    def __getitem__(self, name: str) -> list[RunRecord]:
        return self.records[name]


def records_or_quick(names: list[str], profile: Profile, **run_arguments: Any) -> Section:
    """The records of the experiments ``names`` at ``profile`` (computing only what
    :func:`reacher.experiments.run_experiments` computes there unasked); or, at a profile beyond quick
    where one of them has no run yet, the quick profile's records of all of them, computing nothing:
    a notebook section then shows one budget, and says which (:meth:`Section.banner`).

    Raises ``LookupError`` naming the experiments without a run at the profile returned (not
    computed within ``unasked_core_hours``, or overrides that gave them keys without records): a
    section needs every one.
    """
    records, shown = run_experiments(names, profile, **run_arguments), profile
    if profile.name not in ("smoke", "quick") and not all(records.values()):
        shown = get_profile("quick")
        reading = {key: value for key, value in run_arguments.items() if key in ("processes", "device", "progress")}
        records = run_experiments(names, shown, core_hours=0, **reading)
    missing = [name for name, runs in records.items() if not runs]
    if missing:
        where = f"the {shown.name!r} profile" + (f" (nor at {profile.name!r})" if shown is not profile else "")
        raise LookupError(
            f"no runs of {missing} at {where}, and this section needs them all: they cost more than "
            f"unasked_core_hours={profile.unasked_core_hours:g} lets a notebook compute, or overrides changed their "
            f"keys. Compute them with `python -m reacher.experiments run {' '.join(missing)} --profile {shown.name}` "
            f"(an override as `--set NAME=VALUE`), or give the notebook a larger unasked_core_hours")
    return Section(records, shown, profile)
