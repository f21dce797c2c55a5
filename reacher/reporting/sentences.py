"""The notebooks' computed sentences: a success table's rows, orderings and reach verdicts in words.

Every number a sentence gives comes from the table it is handed (:func:`reacher.reporting.success.success_table`
and its relatives), so a notebook's text cannot disagree with its tables.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from reacher.reporting.success import CONSTANT_LABEL, RANDOM_LABEL, SAME_EPISODES_COLUMN


def spread(row: pd.Series) -> str:
    """A row's interval as "kind low–high", or that one run has none."""
    return f"{row['interval']} {row['low']:.1f}–{row['high']:.1f}" if row["n"] > 1 else "one run, no interval"


def describe_row(label: str, row: pd.Series, corners: list[tuple[float, float] | None] | None = None) -> str:
    """One row of a success table in words: mean success with its interval and n, the thesis' mean
    where the row has one, mean steps, direct reach, the runs at a corner (which corners, where
    ``corners`` gives each run's), the critic's sign agreement where the table has it, and the
    row's verdict. A row without runs says so."""
    if row["n"] == 0:
        return f"{label}: no runs yet"
    parts = [f"{spread(row)}, n = {row['n']}"]
    if pd.notna(row.get("thesis mean", np.nan)):
        parts.append(f"thesis {row['thesis mean']:.1f} %")
    parts.append(f"{row['mean steps']:.0f} mean steps")
    reach = row.get("direct reach", "")
    if isinstance(reach, float) and not np.isnan(reach):
        parts.append(f"direct reach {reach:.0f} %")
    elif isinstance(reach, str) and reach:
        parts.append(f"direct reach {reach}")
    at_corner = row.get("runs at a corner", "")
    if at_corner:
        found = [c for c in corners or [] if c is not None]
        parts.append(f"{at_corner} runs at a corner"
                     + (f": {', '.join(str(tuple(int(x) for x in c)) for c in found)}" if found else ""))
    if pd.notna(row.get("critic agreement", np.nan)):
        parts.append(f"critic agreement {row['critic agreement']:.2f}")
    if row.get("verdict"):
        parts.append(f"verdict: {row['verdict']}")
    return f"{label} {row['mean']:.1f} % ({'; '.join(parts)})"


def ordering_sentence(table: pd.DataFrame, order: list[str], corners: dict[str, list] | None = None) -> str:
    """Each of ``order``'s rows in words, then whether their means and intervals fall in that order
    (the thesis' ordering, best first), and which of them reach: mean steps below the best
    constant action's on the row's own test episodes. A label without a row is named as missing."""
    rows = table.set_index("experiment")
    present = [label for label in order if label in rows.index and rows.loc[label, "n"] > 0]
    missing = [label for label in order if label not in present]
    text = "; ".join(describe_row(label, rows.loc[label], (corners or {}).get(label)) for label in present) + ". "
    if missing:
        text += f"No runs yet of {', '.join(missing)}: the thesis' ordering cannot be judged. "
    else:
        means = [rows.loc[label, "mean"] for label in order]
        holds = all(a > b for a, b in zip(means, means[1:], strict=False))
        apart = all(rows.loc[a, "low"] > rows.loc[b, "high"] for a, b in zip(order, order[1:], strict=False))
        text += (f"The thesis' ordering {'holds' if holds else 'does not hold'} in the means"
                 + (", and the intervals do not overlap. " if holds and apart
                    else ", and the intervals overlap. " if holds else ". "))
    best_here = rows[SAME_EPISODES_COLUMN]
    reach = [label for label in present if rows.loc[label, "mean steps"] < best_here[label]]
    return (text + "Below the best constant action's mean steps on their own test episodes (a closed-loop reach; "
            + ", ".join(f"{label}: {best_here[label]:.0f}" for label in present) + "): "
            + (", ".join(reach) if reach else "none") + ".")


def reach_sentence(table: pd.DataFrame, planned: dict[str, int], profile_name: str) -> str:
    """Which learned rows of a :func:`reacher.reporting.success.reach_verdicts` table reach, which
    do not (and what they miss), which have no runs yet, each with how many of its ``planned`` runs
    it has where not all have landed; then every learned row in words."""
    rows = table.set_index("experiment")
    learned = rows[rows["reaches"] != "reference"]

    def so_far(label: str) -> str:
        n, of = int(learned.loc[label, "n"]), planned.get(label, 0)
        return f" on {n} of its {of} runs so far" if n < of else ""

    reach = [label for label, r in learned.iterrows() if r["reaches"] == "reaches"]
    miss = [label for label, r in learned.iterrows() if r["reaches"].startswith("does not")]
    waiting = [label for label, r in learned.iterrows() if r["reaches"] == "no runs yet"]
    reaching = ", ".join(label + so_far(label) for label in reach) or "none"
    return (f"At `{profile_name}`, against the best constant action's {rows.loc[CONSTANT_LABEL, 'mean steps']:.0f} "
            f"mean steps: **reach**: {reaching}; **do not reach**: "
            + (", ".join(f"{label}{so_far(label)} ({learned.loc[label, 'reaches'][len('does not reach: '):]})"
                         for label in miss) or "none")
            + (f"; no runs yet: {', '.join(waiting)}" if waiting else "") + ". "
            + "; ".join(describe_row(label, learned.loc[label]) for label in learned.index) + ".")


def verdict_sentence(table: pd.DataFrame, labels: list[str]) -> str:
    """The reference levels (random policy, best constant action), then each of ``labels``' rows in words."""
    rows = table.set_index("experiment")
    random, constant = rows.loc[RANDOM_LABEL], rows.loc[CONSTANT_LABEL]
    return (f"Random policy {random['mean']:.1f} %, best constant action {constant['mean']:.1f} % "
            f"({constant['mean steps']:.0f} mean steps). "
            + "; ".join(describe_row(label, rows.loc[label]) for label in dict.fromkeys(labels)) + ".")


def ablation_sentence(ablation: pd.DataFrame, runs: pd.DataFrame, references: dict[str, float],
                      critic_alone_label: str, profile_name: str) -> str:
    """What the corner ablation shows (:func:`reacher.reporting.tables.ablation_summary` of
    :func:`reacher.reporting.tables.diagnosed_runs`): the parallel variants' runs at a corner and
    below the best corner's level, their cells' mean steps against the reference levels
    (``references``: mean steps of "corner (+1, +1)", "corner (+1, −1)", "best constant action"),
    the critics' sign agreement at the end, and with the actor held still."""
    parallel, baseline = ablation[ablation["variant"] != "ddpg"], ablation[ablation["variant"] == "ddpg"]
    parallel_runs = runs[runs["variant"] != "ddpg"]
    best_corner = min(references["corner (+1, +1)"], references["corner (+1, −1)"])
    alone = ablation[ablation["cell"] == critic_alone_label].set_index("variant")

    def between(rows: pd.DataFrame, column: str) -> str:
        return f"between {rows[column].min():.2f} and {rows[column].max():.2f}" if len(rows) else "not measured yet"

    steps = (f"their cells' mean test steps lie between {parallel['mean steps'].min():.0f} and "
             f"{parallel['mean steps'].max():.0f}" if len(parallel) else "no parallel cell has runs")
    below = int((parallel_runs["mean_steps"] < best_corner - 50).sum())
    return (f"In the parallel variants' {len(parallel)} cells, {int(parallel_runs['at corner'].sum())} of "
            f"{len(parallel_runs)} runs end at a corner and {below} end 50 steps or more below the best "
            f"corner's level; {steps} (corners: "
            f"{references['corner (+1, +1)']:.0f} and {references['corner (+1, −1)']:.0f}; best constant action: "
            f"{references['best constant action']:.0f}). Their critics' sign agreement at the end lies "
            f"{between(parallel, 'agreement at the end')}, the baseline's {between(baseline, 'agreement at the end')}. "
            "With the actor held still (*critic alone*): "
            + (", ".join(f"{variant} {row['agreement at the end']:.2f}" for variant, row in alone.iterrows())
               or "no runs yet")
            + f" (`{profile_name}` records: {len(runs)} runs).")


def schedule_sentence(schedules: pd.DataFrame) -> str:
    """What a :func:`reacher.reporting.tables.schedule_comparison` table shows, per variant: the
    second schedule's success and mean steps, their differences from the first's with the exact
    permutation p-values, whether either differs at p < 0.05, its runs at a corner, and the
    smallest difference these n could have found."""
    parts = []
    for _, row in schedules.dropna(subset=["success p"]).iterrows():
        first = schedules[(schedules["variant"] == row["variant"]) & (schedules["schedule"] != row["schedule"])].iloc[0]
        differs = [what for what in ("success", "steps") if row[f"{what} p"] < 0.05]
        parts.append(
            f"{row['variant']}: {row['schedule']} {row['success %']:.1f} % and {row['mean steps']:.0f} mean steps, "
            f"{row['success difference']:+.1f} points and {row['steps difference']:+.0f} steps from the runs in "
            f"{first['schedule']} (p = {row['success p']:.2f} and {row['steps p']:.2f}; "
            f"{row['runs at a corner']} runs at a corner); "
            + (f"the schedules differ in {' and '.join(differs)}" if differs else "no difference found")
            + f", and {row['n']} against {first['n']} runs would miss a true difference below about "
            f"{row['success detectable']:.0f} points of success or {row['steps detectable']:.0f} mean steps")
    return ("; ".join(parts) + ".") if parts else "No variant has runs in both schedules yet."


def significant_pairs_sentence(pairs: pd.DataFrame, level: float = 0.05) -> str:
    """The pairs of an :func:`reacher.reporting.statistics.ordering_tables` pairs table whose success
    means differ at permutation p < ``level``, each with its p and probability of improvement."""
    significant = pairs[(pairs["measure"] == "success") & (pairs["permutation p"] < level)]
    return f"Pairs whose success means differ at p < {level:g}: " + (
        ", ".join(f"{r['X']} against {r['Y']} (p = {r['permutation p']:.3f}, P(X > Y) = {r['P(X > Y)']:.2f})"
                  for _, r in significant.iterrows()) if len(significant) else "none") + "."
