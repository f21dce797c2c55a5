"""The README's results block, generated from the committed tables so that it never states a number
the tables do not hold. ::

    python -m reacher.reporting.readme          # rewrite the block between the markers
    python -m reacher.reporting.readme --check  # exit 1 where the README's block differs

``tests/test_reporting.py`` fails when the README's block differs from what the tables give.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from reacher import paths
from reacher.reporting.curves import REACH_DIRECT, REACH_STEPS
from reacher.reporting.time_to_reach import load_time_to_reach, time_to_reach_table

BEGIN, END = "<!-- results:begin (python -m reacher.reporting.readme) -->", "<!-- results:end -->"
THESIS_ROWS = ("DDPG baseline", "distributed DDPG", "asynchronous DDPG")


def _physical_rows(table: Path) -> list[str]:
    frame = pd.read_csv(table).set_index("experiment")
    lines = []
    for row in THESIS_ROWS:
        if row not in frame.index:
            continue
        r = frame.loc[row]
        interval = "" if pd.isna(r["low"]) else f", {r['interval']} {r['low']:.1f}–{r['high']:.1f}"
        lines.append(f"| {row} | {int(r['n'])} | {r['mean']:.1f} %{interval} | {r['mean steps']:.0f} | "
                     f"{r['runs at a corner']} | {r['thesis mean']:.1f} % |")
    return lines


def reproduce_sentence(measured: dict) -> str:
    """What ``bench/bench_reproduce.py`` measured: a fresh clone's ``python3 dev.py reproduce``."""
    seconds, changed = measured["seconds"], measured["git_status_after"]
    return (f"A fresh clone's `python3 dev.py reproduce` (`bench/bench_reproduce.py`, commit "
            f"{measured['commit'][:7]}, {measured['machine']['cpu_count']} cores): {seconds['total'] / 60:.1f} min, "
            f"of which setup {seconds['setup'] / 60:.1f} min; load average {measured['load_average_before']:.2f} "
            f"before it and at most {measured['load_average_most']:.2f} during it (its own work included); "
            + ("`git status` clean after it." if not changed else
               f"{len(changed)} files changed after it: {', '.join(line[3:] for line in changed[:5])}"
               + (" …" if len(changed) > 5 else "") + "."))


def _learned_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """A success table's rows of our learners with runs: not the reference policies (the corners, the
    Jacobian controller), which are no runs of ours."""
    return frame[(frame["verdict"] != "reference") & (frame["n"] > 0)]


def pixel_learner_sentence(frame: pd.DataFrame, table: str) -> str:
    """The pixel learners' row with the fewest mean steps (``experimentsPixelLearner``), beside the
    best constant action on the same episodes and the bar a run reaches by
    (:data:`reacher.reporting.curves.REACH_DIRECT`, :data:`~reacher.reporting.curves.REACH_STEPS`)."""
    learned = _learned_rows(frame)
    if learned.empty:
        return f"No learner from pixels alone has runs at quick yet ([`{table}`]({table}))."
    best = learned.loc[learned["mean steps"].idxmin()]
    constant = best["best constant's mean steps (same episodes)"]
    meets = best["direct reach"] >= REACH_DIRECT and best["mean steps"] <= REACH_STEPS
    return (f"The best learner from pixels alone at quick ([`{table}`]({table})): {best['experiment']}, "
            f"{int(best['n'])} run{'s' if best['n'] != 1 else ''}, {best['mean']:.1f} % success, direct reach "
            f"{best['direct reach']:.1f} %, {best['mean steps']:.0f} mean steps (the best constant action "
            f"{constant:.0f} on the same episodes); its mean {'meets' if meets else 'misses'} the bar of "
            f"direct reach ≥ {REACH_DIRECT:g} % and mean steps ≤ {REACH_STEPS:g}, which each of 3 seeds must meet.")


def results_block(root: Path | None = None) -> str:
    """The block's Markdown, from ``results/full/tables/experimentsPhysicalStates.csv``, the quick
    end-to-end table, the fresh clone's reproduce time and the time-to-reach benchmark, each named
    with its file."""
    root = root or paths.ROOT
    lines = [BEGIN, ""]
    full = root / "results" / "full" / "tables" / "experimentsPhysicalStates.csv"
    if full.exists():
        lines += ["Thesis 6.1 at its budget (15 runs × 1.6 M steps planned; n: the runs notebook 04 last read at "
                  "`full`), from",
                  f"[`{full.relative_to(root)}`]({full.relative_to(root)}):", "",
                  "| algorithm | n | success (mean, interval) | mean steps | runs at a corner | thesis |",
                  "|---|---|---|---|---|---|", *_physical_rows(full), ""]
    end_to_end = root / "results" / "quick" / "tables" / "experimentsEndToEnd.csv"
    if end_to_end.exists():
        frame = pd.read_csv(end_to_end)
        learned = _learned_rows(frame)
        corners = int((learned["runs at a corner"].astype(str).str.split(" of ").str[0].replace("not checked", "0")
                       .astype(int) > 0).sum())
        lines += [f"End to end from pixels at quick "
                  f"([`{end_to_end.relative_to(root)}`]({end_to_end.relative_to(root)})): "
                  f"{corners} of the {len(learned)} learned rows with runs have runs acting as a corner's "
                  "constant action.", ""]
    pixel = root / "results" / "quick" / "tables" / "experimentsPixelLearner.csv"
    if pixel.exists():
        lines += [pixel_learner_sentence(pd.read_csv(pixel), str(pixel.relative_to(root))), ""]
    reproduce = root / "results" / "quick" / "reproduce_time.json"
    if reproduce.exists():
        lines += [reproduce_sentence(json.loads(reproduce.read_text())), ""]
    benchmark = load_time_to_reach(root / "results" / "quick" / "time_to_reach.json")
    if benchmark is not None:
        reach = time_to_reach_table(benchmark)
        lines += ["Time to reach on one core (`bench/bench_time_to_reach.py`, "
                  f"{benchmark['machine']['platform']}):", ""]
        for _, row in reach.iterrows():
            got = (f"median {row['median seconds']:.0f} CPU s ({row['seconds (range)']} s)"
                   if pd.notna(row["median seconds"]) else f"not within {row['cap (s)']:.0f} CPU s")
            lines.append(f"- {row['learner']}: {row['reached']} seeds reached, {got}")
        lines.append("")
    return "\n".join([*lines, END])


def readme_with_block(readme: str, block: str) -> str:
    """``readme`` with its block replaced (``ValueError`` where the markers are missing)."""
    if BEGIN not in readme or END not in readme:
        raise ValueError(f"README.md has no results block: expected the markers {BEGIN!r} and {END!r}")
    head, rest = readme.split(BEGIN, 1)
    return head + block + rest.split(END, 1)[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Regenerate (or --check) the README's results block.")
    parser.add_argument("--check", action="store_true", help="exit 1 where the block differs from the tables")
    args = parser.parse_args(argv)
    readme_path = paths.ROOT / "README.md"
    readme = readme_path.read_text()
    updated = readme_with_block(readme, results_block())
    if args.check:
        if updated != readme:
            print("README.md's results block differs from the committed tables: run python -m reacher.reporting.readme")
            return 1
        return 0
    paths.write_atomic(readme_path, updated)
    return 0


if __name__ == "__main__":
    sys.exit(main())
