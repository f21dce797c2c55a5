"""Success-rate tables that say what each number is: each row's protocol beside the thesis', the
reference policies and the corners of the action square as rows, how many runs end at a corner,
the direct reach, an interval called what it is, and a verdict computed from these.

One detector of corner runs everywhere (:func:`reacher.learning.evaluation.matching_corner`: the
run scored exactly what a corner's constant action scores on the same test episodes), so it holds
for actors on pixels as well as on states.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from reacher.experiments import EXPERIMENTS, RunRecord, load_records, run_specs, scores_table
from reacher.learning.evaluation import CORNERS, direct_reach, matching_corner, reference_outcomes
from reacher.profiles import Profile, get_profile
from reacher.reporting import thesis
from reacher.reporting.tables import bootstrap_interval

PLANAR_DYNAMICS = ("reacher/PlanarReacher-v0", "reacher/EncodedPlanarReacher-v0", "reacher/PixelPlanarReacher-v0")
"""The reachers whose arm moves as the planar reacher's: a constant action, which sees nothing, scores
the same on their seeded episodes, so the planar corners and references are theirs too."""
PLANAR = PLANAR_DYNAMICS[0]
REFERENCES = ("reference_random", "reference_constant", "reference_jacobian")
"""The reference policies' experiments, rows of every success table where their records exist."""
RANDOM_LABEL = EXPERIMENTS["reference_random"].label
CONSTANT_LABEL = EXPERIMENTS["reference_constant"].label
CONSTANT_COLUMN = "runs acting as a constant"
"""The column that counts the runs whose actor acts as one constant action (any, not only a
corner: its final diagnostics' action spread across the probe states is ≈ 0): "k of n", or "k of m
diagnosed (u not)" where u of its runs' records predate those diagnostics, "not diagnosed" where all
do (:func:`constant_count` reads it)."""
SAME_EPISODES_COLUMN = "best constant's mean steps (same episodes)"
"""The best constant action's mean steps on a row's own test episodes: what its verdict and its
reach compare the row's mean steps with (the reference row's are measured on other episodes)."""
NOT_RECORDED = "not recorded"
"""The direct reach of a row whose records predate the per-episode steps it needs."""
MARK = "*"
"""Appended to a raw score that is a corner's constant action's."""


def corner_label(corner: tuple[float, float]) -> str:
    return f"corner ({corner[0]:+.0f}, {corner[1]:+.0f})"


def our_protocol(name: str, profile: Profile, device: str = "cpu", done: int | None = None) -> str:
    """Experiment ``name``'s protocol under ``profile`` in words: its pretraining where it observes
    through a pretrained model, runs, steps, workers and their schedule, tests; an inverse model's
    data and batches; a reference policy's tests. ``done``: the runs that exist, said where fewer."""
    specs = run_specs(name, profile, device)
    if done is not None and done < len(specs):
        return f"{done} of {len(specs)} runs done: " + our_protocol(name, profile, device)
    c, runs = specs[0].config, len(specs)
    if "steps" in c:
        workers = ""
        if "workers" in c:
            workers = f", {c['workers']} workers ({c['hyperparameters'].get('schedule', 'processes')})"
        learning = f"{c['steps']:,} steps{workers}, {c['test_episodes']} test episodes"
        if "settings" in c:  # an algorithm of Stable-Baselines3's: its settings
            learning += f"; {c['settings']}"
        if "representation" not in c:
            return f"{runs} run{'s' * (runs > 1)} × {learning}"
        pretrainings = run_specs(c["representation"]["experiment"], profile, device)
        p = pretrainings[0].config
        return (f"{len(pretrainings)} pretraining{'s' * (len(pretrainings) > 1)} of {p['batches']:,} batches "
                f"(memory of {p['memory']['episodes']} episodes) × {runs // len(pretrainings)} DDPG runs of {learning}")
    if "batches" in c:
        return (f"{runs} model{'s' * (runs > 1)} × {c['tests']} tests × {c['test_episodes']} episodes; "
                f"{c['data_episodes']} random episodes, {c['batches']:,} batches of {c['batch_size']}")
    return f"{c['tests']} tests × {c['test_episodes']} episodes"


def best_constant(references: dict[str, list[RunRecord]]) -> tuple[float, float] | None:
    """The best constant action of the reference records (None without them)."""
    records = references.get("reference_constant") or []
    return tuple(float(a) for a in records[0].extra["action"]) if records else None


def marked_scores(records: dict[str, list[RunRecord]], best: tuple[float, float] | None = None) -> pd.DataFrame:
    """:func:`reacher.experiments.scores_table` with, per test, the corner whose constant action it
    scored (``corner``: its label, ``""`` for none, None where not checked: a reacher other than the
    planar dynamics) and its direct reach (``direct reach``, NaN where the record does not keep each
    episode's steps; the corners and ``best`` are the constant actions it discounts)."""
    scores = scores_table(records)
    constants = CORNERS + ((best,) if best is not None else ())
    corners, reach, constant, best_steps = [], [], [], []
    for _name, runs in records.items():
        for record in runs:
            planar = record.config.get("env_id", PLANAR) in PLANAR_DYNAMICS
            final = (record.diagnostics or {}).get("final", {})
            for test in record.tests:
                constant.append(final.get("constant"))
                best_steps.append(float(reference_outcomes(test.episodes, test.test_seed, tuple(best))[0].mean())
                                  if planar and best is not None else float("nan"))
                corner = matching_corner(test.to_dict()) if planar else None
                corners.append((corner_label(corner) if corner else "") if planar else None)
                measured = direct_reach(test.to_dict(), constants) if planar else None
                reach.append(100 * measured[0] if measured else float("nan"))
    return scores.assign(corner=pd.Series(corners, index=scores.index, dtype=object),
                         **{"direct reach": pd.Series(reach, index=scores.index, dtype=float),
                            "constant": pd.Series(constant, index=scores.index, dtype=object),
                            SAME_EPISODES_COLUMN: pd.Series(best_steps, index=scores.index, dtype=float)})


def reference_scores(references: dict[str, list[RunRecord]]) -> pd.DataFrame:
    """:func:`marked_scores` of the reference policies, and the four corners as rows of their own,
    played on the same test episodes as the uniformly random policy's record."""
    best = best_constant(references)
    scores = marked_scores(references, best)
    random_runs = references.get("reference_random") or []
    rows = []
    for corner in CORNERS:
        for record in random_runs:
            for test in record.tests:
                steps, successes = reference_outcomes(test.episodes, test.test_seed, corner)
                outcome = {"episode_steps": steps.tolist(), "episode_successes": successes.tolist()}
                reach = direct_reach({**test.to_dict(), **outcome}, CORNERS + ((best,) if best else ()))
                rows.append({"experiment": "corner", "label": corner_label(corner), "run": 0, "seed": record.seed,
                             "test": test.test, "test_seed": test.test_seed, "episodes": test.episodes,
                             "success_rate": float(successes.mean()), "mean_steps": float(steps.mean()),
                             "mean_return": float("nan"), "corner": corner_label(corner),
                             "direct reach": 100 * reach[0] if reach else float("nan"), "constant": True})
    return pd.concat([scores, pd.DataFrame(rows, columns=scores.columns)], ignore_index=True)


def interval(success: np.ndarray) -> tuple[str, float, float]:
    """The interval of a row's mean success, named for what it is: a 95 % bootstrap interval from
    5 values on, the range [min, max] below (a bootstrap of 2–4 values is little more), none for 1."""
    if len(success) >= 5:
        return ("bootstrap 95 %", *bootstrap_interval(success))
    if len(success) >= 2:
        return "range (n < 5)", float(success.min()), float(success.max())
    return "none (n = 1)", float("nan"), float("nan")


def score_summary(scores: pd.DataFrame, thesis: pd.DataFrame | None = None,
                  protocols: dict[str, str] | None = None) -> pd.DataFrame:
    """One row per label of ``scores`` (one row per test: ``label``, ``run``, ``success_rate``,
    ``mean_steps``, and where :func:`marked_scores` made them ``corner`` and ``direct reach``): n
    tests, success in % (mean, SD (n − 1), max, min, :func:`interval`), mean steps, the runs at a
    corner, the direct reach in %, our protocol; then the thesis' numbers for the same row
    (matched on ``experiment`` = label; its ``protocol`` as ``thesis protocol``)."""
    rows = []
    for label, group in scores.groupby("label", sort=False):
        success = 100.0 * group["success_rate"].to_numpy()
        kind, low, high = interval(success)
        row = {"experiment": label, "n": len(success), "mean": success.mean(),
               "SD": success.std(ddof=1) if len(success) > 1 else float("nan"),
               "max": success.max(), "min": success.min(), "interval": kind, "low": low, "high": high,
               "mean steps": group["mean_steps"].mean(), "runs at a corner": "", CONSTANT_COLUMN: "",
               "direct reach": "", SAME_EPISODES_COLUMN: float("nan"), "protocol": (protocols or {}).get(label, "")}
        if "corner" in group:
            if group["corner"].isna().any():
                row["runs at a corner"] = "not checked"
            else:  # a run is at a corner when every one of its tests is
                at_corner = group.groupby("run")["corner"].agg(lambda c: (c != "").all())
                row["runs at a corner"] = f"{int(at_corner.sum())} of {len(at_corner)}"
            if "constant" in group and group["experiment"].iloc[0] != "corner":
                constant = group.groupby("run")["constant"].first()
                diagnosed = constant.dropna().astype(bool)
                undiagnosed = len(constant) - len(diagnosed)
                row[CONSTANT_COLUMN] = ("not diagnosed" if diagnosed.empty else
                                        f"{int(diagnosed.sum())} of {len(diagnosed)}"
                                        + (f" diagnosed ({undiagnosed} not)" if undiagnosed else ""))
            if SAME_EPISODES_COLUMN in group and group[SAME_EPISODES_COLUMN].notna().all():
                row[SAME_EPISODES_COLUMN] = group[SAME_EPISODES_COLUMN].mean()
            reach = group["direct reach"].dropna()
            row["direct reach"] = (NOT_RECORDED if reach.empty
                                   else round(float(reach.mean()), 1) if len(reach) == len(group)
                                   else f"{reach.mean():.1f} ({len(reach)} of {len(group)} tests)")
        rows.append(row)
    table = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
    return table if thesis is None else beside_thesis(table, thesis)


SUMMARY_COLUMNS = ["experiment", "n", "mean", "SD", "max", "min", "interval", "low", "high", "mean steps",
                   "runs at a corner", CONSTANT_COLUMN, "direct reach", SAME_EPISODES_COLUMN, "protocol"]


def beside_thesis(table: pd.DataFrame, thesis: pd.DataFrame) -> pd.DataFrame:
    """``table`` with the thesis' numbers of the same rows (matched on ``experiment``) as ``thesis …`` columns."""
    renamed = thesis.rename(columns={c: f"thesis {c}" for c in thesis.columns if c != "experiment"})
    table = table.merge(renamed, on="experiment", how="left")
    text = [c for c in renamed.columns if c != "experiment" and not pd.api.types.is_numeric_dtype(renamed[c])]
    table[text] = table[text].fillna("")
    return table


def corner_count(runs_at_a_corner: object) -> tuple[int, int] | None:
    """A row's ``runs at a corner`` ("k of n") as (k, n); None where it is no count ("not checked", empty)."""
    at_corner, _, of = str(runs_at_a_corner).partition(" of ")
    return (int(at_corner), int(of)) if at_corner.isdigit() and of.isdigit() else None


def constant_count(runs_acting_as_a_constant: object) -> tuple[int, int, int] | None:
    """A row's :data:`CONSTANT_COLUMN` as (constant runs, runs diagnosed, runs not diagnosed); None where
    it is no count ("not diagnosed", empty)."""
    match = re.fullmatch(r"(\d+) of (\d+)(?: diagnosed \((\d+) not\))?", str(runs_acting_as_a_constant))
    return None if match is None else (int(match[1]), int(match[2]), int(match[3] or 0))


def constant_caveat(count: tuple[int, int, int]) -> str:
    """What a verdict says of a row's constant runs (:func:`constant_count`'s count), those not
    diagnosed named, so that a partial count does not read as the whole."""
    k, diagnosed, undiagnosed = count
    return (f"{k} of {diagnosed + undiagnosed} runs acting as a constant"
            + (f" ({undiagnosed} not diagnosed)" if undiagnosed else ""))


def every_run_at_a_corner(runs_at_a_corner: object) -> bool:
    """Whether a row's ``runs at a corner`` ("k of n") counts every one of its runs."""
    count = corner_count(runs_at_a_corner)
    return count is not None and count[0] == count[1]


def reference_levels(table: pd.DataFrame) -> tuple[tuple[float, float, float] | None, list[float], float | None]:
    """The random policy's (mean, low, high), each corner's mean success and the best constant
    action's mean steps, from a table's reference rows (None, [] and None where it has none)."""
    rows = table.set_index("experiment")
    random = tuple(rows.loc[RANDOM_LABEL, ["mean", "low", "high"]]) if RANDOM_LABEL in rows.index else None
    best = rows.loc[CONSTANT_LABEL, "mean steps"] if CONSTANT_LABEL in rows.index else None
    return random, [rows.loc[corner_label(c), "mean"] for c in CORNERS if corner_label(c) in rows.index], best


def verdict(row: pd.Series | dict, random: tuple[float, float, float] | None, corners: list[float],
            thesis_mean: float | None = None, best_steps: float | None = None) -> str:
    """A row's verdict from its interval and the reference levels, one rule for every table, in
    this order: every run at a corner, or acting as one constant; at the random policy's level (its
    interval and the random policy's overlap); at a corner's level (its interval holds a corner's
    success); no better than the best constant action (mean steps at or above its mean steps on the
    row's own test episodes, :data:`SAME_EPISODES_COLUMN`, else ``best_steps``, its reference row's);
    then where it lies against the corners, and against the thesis' mean. Where some of its runs
    are at a corner or act as a constant, it starts by saying how many, so no such row reads as a
    plain "above". ``random``: the random policy's (mean, low, high); ``corners``: each corner's
    mean success."""
    n = int(row["n"])
    if n == 0:
        return "no runs yet"
    low, high = (row["low"], row["high"]) if n > 1 else (row["mean"], row["mean"])
    has_thesis = thesis_mean is not None and not pd.isna(thesis_mean)
    single = "one run, no interval: " if n == 1 else ""
    beside = f" ({row['mean']:.0f} % against the thesis' {thesis_mean:.0f} %)" if single and has_thesis else ""
    corner_runs = corner_count(row.get("runs at a corner", ""))
    constant_runs = constant_count(row.get(CONSTANT_COLUMN, ""))
    if corner_runs is not None and corner_runs[0] == corner_runs[1]:
        return single + ("its actor is a corner's constant action" if n == 1 else "every run at a corner") + beside
    if constant_runs is not None and constant_runs[0] == constant_runs[1] and not constant_runs[2]:
        return single + ("its actor acts as one constant action" if n == 1 else "every run acts as a constant") + beside
    caveats = [f"{corner_runs[0]} of {corner_runs[1]} runs at a corner"] if corner_runs and corner_runs[0] else []
    if constant_runs and constant_runs[0]:
        caveats.append(constant_caveat(constant_runs))
    single += "".join(f"{caveat}; " for caveat in caveats)
    if random is not None and low <= random[2] and random[1] <= high:
        return single + "at the random policy's level" + beside
    if any(low <= level <= high for level in corners):
        return single + "at a corner's level" + beside
    own = row.get(SAME_EPISODES_COLUMN, np.nan)
    best_steps = own if not pd.isna(own) else best_steps
    if best_steps is not None and not pd.isna(row.get("mean steps", np.nan)) and row["mean steps"] >= best_steps:
        return single + (f"no better than the best constant action (mean steps {row['mean steps']:.0f} ≥ "
                         f"{best_steps:.0f})") + beside
    where = "" if not corners else ("above every corner's level" if low > max(corners) else
                                    "below every corner's level" if high < min(corners) else
                                    "between the corners' levels")
    if not has_thesis:
        return single + where
    if n == 1:
        against = f"{row['mean']:.0f} % against the thesis' {thesis_mean:.0f} %"
    elif low <= thesis_mean <= high:
        against = "the interval holds the thesis' mean"
    else:
        against = "above the thesis'" if low > thesis_mean else "below the thesis'"
    return single + (f"{where}; {against}" if where else against)


def with_verdicts(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` (from :func:`score_summary`, reference rows included) with a ``verdict`` column
    judged against its own random policy's, corners' and best constant action's rows."""
    random, corners, best = reference_levels(table)
    references = {RANDOM_LABEL, *map(corner_label, CORNERS), *(EXPERIMENTS[n].label for n in REFERENCES)}
    return table.assign(verdict=[
        "reference" if row["experiment"] in references
        else verdict(row, random, corners, row.get("thesis mean"), best) for _, row in table.iterrows()])


def reach_verdicts(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` (from :func:`success_table`, the best constant action's row included) with a
    ``reaches`` column: "reaches" where a row's mean steps are below the best constant action's
    and none of its runs is at a corner or acts as a constant (a closed-loop reach, which neither a
    spinning arm nor a fixed action passes), else which of these it misses."""
    rows = table.set_index("experiment")
    best = rows.loc[EXPERIMENTS["reference_constant"].label, "mean steps"]

    def reaches(row: pd.Series) -> str:
        if row["verdict"] == "reference":
            return "reference"
        if row["n"] == 0:
            return "no runs yet"
        count, misses = corner_count(row["runs at a corner"]), []
        if count is None:
            misses.append("its corners not checked")
        elif count[0]:
            misses.append(f"{row['runs at a corner']} runs at a corner")
        constant = constant_count(row.get(CONSTANT_COLUMN, ""))
        if constant is not None and constant[0]:
            misses.append(constant_caveat(constant))
        own = row.get(SAME_EPISODES_COLUMN, np.nan)
        level = own if not pd.isna(own) else best  # on the row's own episodes where measured
        if row["mean steps"] >= level:
            misses.append(f"mean steps {row['mean steps']:.0f} ≥ the best constant action's {level:.0f}")
        return "does not reach: " + "; ".join(misses) if misses else "reaches"

    return table.assign(reaches=[reaches(row) for _, row in table.iterrows()])


def success_table(records: dict[str, list[RunRecord]], references: dict[str, list[RunRecord]], profile: Profile,
                  thesis: pd.DataFrame | None = None, device: str = "cpu") -> pd.DataFrame:
    """A success-rate table: one row per label of ``records`` (experiment name → its runs; a name
    without runs yet is a row with n = 0 and the verdict "no runs yet") beside the thesis' row
    (``thesis``: ``experiment``, its numbers, ``protocol``), then the reference policies of
    ``references`` and the four corners as rows, each with its protocol, corner runs,
    direct reach and verdict (:func:`with_verdicts`)."""
    protocols = {record.label: our_protocol(name, profile, device, len(runs)) for name, runs in records.items()
                 for record in runs}
    reference_protocol = {EXPERIMENTS[name].label: our_protocol(name, profile) for name in references}
    if "reference_random" in references:
        reference_protocol |= {corner_label(c): f"{reference_protocol[RANDOM_LABEL]} (the random policy's)"
                               for c in CORNERS}
    best = best_constant(references)
    ours = pd.concat([score_summary(marked_scores({name: runs}, best), protocols=protocols) if runs else
                      pd.DataFrame([{"experiment": EXPERIMENTS[name].label, "n": 0, "interval": "",
                                     "runs at a corner": "", "direct reach": "",
                                     "protocol": our_protocol(name, profile, device)}],
                                   columns=SUMMARY_COLUMNS)  # a declared row without runs yet says so
                      for name, runs in records.items()], ignore_index=True)
    ours = ours if thesis is None else beside_thesis(ours, thesis)
    levels = score_summary(reference_scores(references), protocols=reference_protocol)
    return with_verdicts(pd.concat([ours, levels], ignore_index=True) if len(levels) else ours)


def beside_quick(table: pd.DataFrame, names: list[str], device: str = "cpu") -> pd.DataFrame:
    """``table``, a :func:`success_table` at a profile beyond quick, with ours at the quick budget
    beside: the n, mean, mean steps, runs at a corner and protocol of each experiment of ``names``
    at the quick profile, in columns ``quick …`` (empty where it has no quick runs)."""
    quick = get_profile("quick")
    at_quick = success_table({name: load_records(name, quick, device) for name in names}, {}, quick, device=device)
    at_quick = at_quick[["experiment", "n", "mean", "mean steps", "runs at a corner", CONSTANT_COLUMN, "protocol"]]
    at_quick = at_quick.rename(columns=lambda c: c if c == "experiment" else f"quick {c}")
    return table.merge(at_quick, on="experiment", how="left")


def raw_scores_table(scores: pd.DataFrame, thesis_table: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per label of :func:`marked_scores`: our raw scores (success in %, in run order; a
    corner's constant action's marked with :data:`MARK`), the runs at a corner, and the thesis' raw
    scores beside where ``thesis_table`` has the row (columns ``experiment``, ``raw``)."""
    def listed(group: pd.DataFrame) -> str:
        return ", ".join(f"{100 * s:.0f}{MARK if c else ''}" for s, c in zip(group["success_rate"], group["corner"]))

    rows = [{"experiment": label, f"ours ({MARK}: a corner's constant action)": listed(group),
             "runs at a corner": score_summary(group)["runs at a corner"].iloc[0]}
            for label, group in scores.groupby("label", sort=False)]
    ours = pd.DataFrame(rows)
    if thesis_table is None:
        return ours
    return ours.merge(thesis_table[["experiment", "raw"]].rename(columns={"raw": "thesis"}), on="experiment",
                      how="left").fillna({"thesis": ""})


__all__ = ["CONSTANT_COLUMN", "CONSTANT_LABEL", "MARK", "NOT_RECORDED", "PLANAR_DYNAMICS", "REFERENCES",
           "SAME_EPISODES_COLUMN", "best_constant", "constant_caveat", "constant_count", "corner_count", "corner_label",
           "every_run_at_a_corner",
           "interval", "marked_scores", "our_protocol", "raw_scores_table", "reach_verdicts", "reference_levels",
           "reference_scores", "score_summary", "success_table", "verdict", "with_verdicts"]


def mujoco_check_table(records: dict[str, list[RunRecord]], sources: dict[str, str],
                       random_return: float) -> tuple[pd.DataFrame, str]:
    """The external check on Gymnasium's MuJoCo reacher: each implementation's mean test return
    over its runs (``records``: experiment name → runs; ``sources``: name → what it is), with the
    interval and SD across runs, the uniformly random policy's return, and the published returns
    (:data:`reacher.reporting.thesis.PUBLISHED_MUJOCO_REACHER`); and each run's return in words."""
    rows, per_run = [], []
    for name, source in sources.items():
        returns = np.array([record.tests[0].mean_return for record in records.get(name, [])])
        if not len(returns):
            continue
        kind, low, high = interval(returns)
        spread = f"; {kind} {low:.2f} … {high:.2f}" if len(returns) > 1 else ""
        rows.append({"source": f"{source} ({len(returns)} run{'s' * (len(returns) > 1)}, mean{spread})",
                     "environment": "Reacher-v5", "steps": f"{records[name][0].config['steps']:,}".replace(",", " "),
                     "return": float(returns.mean()), "±": float(returns.std(ddof=1)) if len(returns) > 1 else None})
        per_run.append(f"{source}: {', '.join(f'{r:.2f}' for r in returns)}")
    rows.append({"source": "uniformly random policy", "environment": "Reacher-v5", "steps": "0",
                 "return": random_return, "±": None})
    table = pd.concat([pd.DataFrame(rows), thesis.PUBLISHED_MUJOCO_REACHER], ignore_index=True)
    return table, f"Per run: {'; '.join(per_run)} (± is the SD over runs)."


LADDER_ERRORS: dict[str, str] = {"target_error_reach": "target error (reach)", "shoulder_error_deg": "shoulder error °",
                                 "elbow_error_deg": "elbow error °"}
"""The held-out errors of a rung's state model that the ladder's table shows, as its columns."""


def ladder_table(pretrained: dict[str, list[RunRecord]], learnt: dict[str, list[RunRecord]],
                 references: dict[str, list[RunRecord]], profile: Profile, device: str = "cpu") -> pd.DataFrame:
    """The budget ladder: :func:`reach_verdicts` of ``learnt``'s rows (one experiment a rung; its
    pretraining's runs in ``pretrained`` under the experiment's ``representation``) with each rung's
    pretraining batches and RL steps (as its records ran them; as ``profile`` plans them where there
    are none yet) and its models' mean held-out errors; the reference rows close it."""
    table = reach_verdicts(success_table(learnt, references, profile, device=device))
    budgets = {}
    for name, runs in learnt.items():
        rung, models = EXPERIMENTS[name].rung, pretrained.get(EXPERIMENTS[name].representation, [])
        errors = {column: np.mean([m.extra["errors"][error] for m in models]) if models else np.nan
                  for error, column in LADDER_ERRORS.items()}
        budgets[EXPERIMENTS[name].label] = {
            "rung": rung + 1,
            "pretraining batches": models[0].config["batches"] if models else profile.ladder_batches[rung],
            "RL steps": runs[0].config["steps"] if runs else profile.ladder_steps[rung], **errors}
    columns = ["rung", "pretraining batches", "RL steps", *LADDER_ERRORS.values()]
    extra = pd.DataFrame([budgets.get(label, {}) for label in table["experiment"]], columns=columns)
    extra = extra.astype({"rung": "Int64", "pretraining batches": "Int64", "RL steps": "Int64"})  # counts, not floats
    return pd.concat([table[["experiment"]], extra, table.drop(columns="experiment")], axis=1)


def ladder_sentence(table: pd.DataFrame) -> str:
    """Per rung of a :func:`ladder_table`: its budgets, its models' target error, its mean success and
    mean steps over n runs and whether it reaches; a rung without runs says so."""
    parts = []
    for _, row in table.dropna(subset=["rung"]).iterrows():
        budget = (f"rung {int(row['rung'])} ({int(row['pretraining batches']):,} batches, "
                  f"{int(row['RL steps']):,} steps)")
        if row["n"] == 0:
            parts.append(f"{budget}: no runs yet")
            continue
        parts.append(f"{budget}: target error {row['target error (reach)']:.3f} of the reach, {row['mean']:.1f} % "
                     f"success and {row['mean steps']:.0f} mean steps over {row['n']} run{'s' * (row['n'] != 1)}, "
                     f"{row['reaches']}")
    return ("; ".join(parts) + ".") if parts else "No rungs declared."


def thesis_budget_price(pretrained: dict[str, list[RunRecord]], learnt: dict[str, list[RunRecord]]) -> str:
    """What the thesis' own budget (the full profile's ``pretrain_batches`` and ``hybrid_steps``)
    would cost one core, priced at the median seconds per batch and per step that the ladder's
    records measured; says so where there are none yet."""
    full = get_profile("full")

    def seconds_per(records: dict[str, list[RunRecord]], unit: str) -> list[float]:
        return [r.training_wall_time / r.config[unit] for runs in records.values() for r in runs
                if r.training_wall_time]

    per_batch, per_step = seconds_per(pretrained, "batches"), seconds_per(learnt, "steps")
    if not per_batch or not per_step:
        return "The thesis' budget is priced once the ladder has records."
    return (f"At the ladder's measured costs (medians: {1000 * np.median(per_batch):.0f} ms a batch, "
            f"{1000 * np.median(per_step):.1f} ms a step) the thesis' {full.pretrain_batches:,} batches would take "
            f"{full.pretrain_batches * np.median(per_batch) / 3600:.1f} core-hours a model and its "
            f"{full.hybrid_steps:,} steps {full.hybrid_steps * np.median(per_step) / 3600:.1f} a run.")
