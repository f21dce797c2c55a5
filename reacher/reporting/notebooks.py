"""Executing the notebooks with papermill: one call per notebook, or all of them in order.

    python -m reacher.reporting.notebooks --profile quick [--rerun] [--only 01 04] [--set overrides='{"seed": 3}']

Parameters are checked against each notebook's ``parameters`` cell before it runs, so a
misspelt one is an error instead of papermill's warning. Executed copies (with outputs) go to
``results/<profile>/notebooks/``; the notebooks in ``notebooks/`` stay without outputs.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
import sys
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from jupyter_client.manager import AsyncKernelManager
from jupyter_core.paths import jupyter_runtime_dir

from reacher import paths
from reacher.profiles import PROFILES, Profile, get_profile, parse_settings

PARAMETER_FORMS: dict[str, tuple[str, Any]] = {
    "device": ("a torch device's name such as 'auto', 'cpu' or 'cuda'", lambda v: isinstance(v, str)),
    "processes": ("None (one per core) or a positive int",
                  lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool) and v > 0)),
    "rerun": ("True or False", lambda v: isinstance(v, bool)),
    "remeasure": ("True or False", lambda v: isinstance(v, bool)),
    "learner_core_hours": ("a non-negative number",
                           lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and v >= 0),
}
"""The notebook parameters besides ``profile`` and ``overrides``: the form each must have."""

NOT_TEXT: dict[str, str] = {
    "overrides": 'a JSON mapping of profile numbers such as \'{"reference_episodes": 100}\'',
    "processes": "null (one per core) or a positive int",
    "rerun": "true or false",
    "remeasure": "true or false",
    "learner_core_hours": "a non-negative number",
}
"""What ``--set`` expects, in JSON's words, of the parameters that take no text (every one of
:data:`PARAMETER_FORMS` but ``device``): for them a value that is not JSON is an error."""


class LocalKernelManager(AsyncKernelManager):
    """The kernel papermill starts, talking over local sockets (IPC) instead of TCP: it never leaves
    this machine, and the kernel has no unencrypted-TCP warning to print on every notebook run. The
    sockets live in Jupyter's runtime folder: by default they are made in the working directory
    (``notebooks/``), where a killed kernel left them behind."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("transport", "ipc")
        runtime = Path(jupyter_runtime_dir())
        runtime.mkdir(parents=True, exist_ok=True)
        kwargs.setdefault("ip", str(runtime / f"reacher-{uuid.uuid4().hex[:12]}-ipc"))
        super().__init__(**kwargs)


def injected_parameters() -> set[str]:
    """The names that papermill's injected cell assigned in this kernel (its source starts with
    ``# Parameters``), read from IPython's input history; none outside IPython or without papermill."""
    try:
        from IPython import get_ipython
    except ImportError:
        return set()
    shell = get_ipython()
    sources = shell.user_ns.get("In", []) if shell is not None else []
    return {target.id for source in sources if isinstance(source, str) and source.startswith("# Parameters")
            for node in ast.parse(source).body if isinstance(node, ast.Assign)
            for target in node.targets if isinstance(target, ast.Name)}


def notebook_profile(profile: Any, overrides: Any = None, **parameters: Any) -> Profile:
    """The profile a notebook's ``parameters`` cell asks for, each parameter checked first: ``profile``
    a profile's name; ``overrides`` a mapping of profile numbers or the same as a JSON string (what
    ``papermill -p overrides '{"reference_episodes": 100}'`` passes); the others as
    :data:`PARAMETER_FORMS` says. A wrong one is a ``ValueError`` naming it and the form expected,
    and so is a name that papermill injected (``-p nosuch 3``) which the notebook does not take:
    papermill itself only warns and runs the notebook without it."""
    declared = {"profile", "overrides", *parameters}
    unknown = sorted(injected_parameters() - declared)
    if unknown:
        raise ValueError(f"unknown notebook parameter {unknown[0]!r}; this notebook takes {sorted(declared)}")
    if not isinstance(profile, str) or profile not in PROFILES:
        raise ValueError(f"notebook parameter profile={profile!r}; expected one of {sorted(PROFILES)}")
    if isinstance(overrides, str):
        try:
            overrides = json.loads(overrides) if overrides.strip() else {}
        except json.JSONDecodeError as error:
            raise ValueError(f"notebook parameter overrides={overrides!r} is not JSON ({error.msg}); expected a "
                             f"mapping such as {{\"reference_episodes\": 100}}, or its JSON string") from None
    if overrides is None:
        overrides = {}
    if not isinstance(overrides, Mapping):
        raise ValueError(f"notebook parameter overrides={overrides!r}; expected a mapping of profile numbers such as "
                         f"{{\"reference_episodes\": 100}}, or its JSON string")
    for name, value in parameters.items():
        if name not in PARAMETER_FORMS:
            raise ValueError(f"unknown notebook parameter {name!r}; expected one of {sorted(PARAMETER_FORMS)}")
        form, valid = PARAMETER_FORMS[name]
        if not valid(value):
            raise ValueError(f"notebook parameter {name}={value!r}; expected {form}")
    return get_profile(profile, **overrides)


def notebook_paths() -> list[Path]:
    """Every notebook of the repository, in section order."""
    return sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def run_notebook(notebook: str | Path, output: str | Path | None = None, profile: str = "quick",
                 **parameters: Any) -> Path:
    """Execute ``notebook`` (a path, or a name like ``"01"`` or ``"01_environments"``) with papermill.

    Raises ``ValueError`` for an unknown notebook, profile or parameter. Returns the executed copy.
    """
    import papermill

    path = _find(notebook)
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; expected one of {sorted(PROFILES)}")
    allowed = papermill.inspect_notebook(str(path))
    unknown = sorted(set(parameters) - set(allowed))
    if unknown:
        raise ValueError(f"{path.name} has no parameter(s) {unknown}; expected some of {sorted(allowed)}")
    output = Path(output) if output else paths.results_dir(profile) / "notebooks" / path.name
    output.parent.mkdir(parents=True, exist_ok=True)
    # "python3" is the kernel of the interpreter running this, whichever environment it is
    papermill.execute_notebook(str(path), str(output), parameters={"profile": profile, **parameters},
                               kernel_name="python3", cwd=str(paths.NOTEBOOKS), progress_bar=False,
                               kernel_manager_class="reacher.reporting.notebooks.LocalKernelManager")
    executed = json.loads(output.read_text())
    paths.write_atomic(output, json.dumps(without_run_details(executed), indent=1, ensure_ascii=False) + "\n")
    return output


WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
RUN_DETAILS = ("start_time", "end_time", "duration")
STYLER_ID = re.compile(r"T_([0-9a-f]{5})(?=[_\"])")
ADDRESS = re.compile(r" at 0x[0-9a-f]+>")
"""An object's repr names its memory address (``<…Styler at 0x7f…>``), another on each run."""


def merged_streams(outputs: list[dict]) -> list[dict]:
    """Outputs with each run of consecutive chunks of one stream (stdout, stderr) joined into one."""
    merged: list[dict] = []
    for output in outputs:
        previous = merged[-1] if merged else None
        if (output.get("output_type") == "stream" and previous is not None
                and previous.get("output_type") == "stream" and previous["name"] == output["name"]):
            text = "".join(previous["text"]) + "".join(output["text"])
            previous["text"] = text.splitlines(keepends=True)
        else:
            merged.append(output)
    return merged


def without_run_details(notebook: dict) -> dict:
    """An executed notebook without what changes from one execution to the next by itself, so that
    re-executing it on unchanged records rewrites the same bytes: the kernel's and papermill's
    timestamps and durations, the random id of papermill's injected cell, the absolute paths of
    this checkout, progress bars (widgets with random model ids, and their rates and times), the
    random ids of pandas Styler tables (numbered in order instead) and the memory addresses in
    object reprs; a stream's chunks are joined. Outputs, parameters and papermill's status stay."""
    tables = 0
    for cell in notebook["cells"]:
        metadata = cell.get("metadata", {})
        metadata.pop("execution", None)
        for name in RUN_DETAILS:
            metadata.get("papermill", {}).pop(name, None)
        if "injected-parameters" in metadata.get("tags", []):
            cell["id"] = "injected-parameters"
        # a progress bar's output (its widget, its last text) is the run's timing, not its result
        # and the kernel splits one print into stream chunks as its timing falls
        if "outputs" in cell:
            cell["outputs"] = merged_streams([output for output in cell["outputs"]
                                              if WIDGET_VIEW not in output.get("data", {})])
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if "text/html" in data:  # a pandas Styler's table ids carry a random uuid
                html = "".join(data["text/html"])
                for uuid_ in dict.fromkeys(STYLER_ID.findall(html)):
                    html = re.sub(f"T_{uuid_}(?=[_\"])", f"T_table{tables}", html)
                    tables += 1
                data["text/html"] = html.splitlines(keepends=True)
            if "text/plain" in data:
                data["text/plain"] = [ADDRESS.sub(">", line) for line in data["text/plain"]]
    notebook["metadata"].pop("widgets", None)
    run = notebook["metadata"].get("papermill", {})
    for name in RUN_DETAILS:
        run.pop(name, None)
    for name in ("input_path", "output_path"):
        if run.get(name):
            where = Path(run[name])
            run[name] = str(where.relative_to(paths.ROOT)) if where.is_relative_to(paths.ROOT) else where.name
    return notebook


def _find(notebook: str | Path) -> Path:
    path = Path(notebook)
    if path.suffix == ".ipynb" and path.exists():
        return path.resolve()
    matches = [p for p in notebook_paths() if p.stem == str(notebook) or p.stem.split("_")[0] == str(notebook)]
    if len(matches) != 1:
        raise ValueError(f"no notebook {notebook!r}; expected one of {[p.stem for p in notebook_paths()]}")
    return matches[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reacher.reporting.notebooks", description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="quick", choices=sorted(PROFILES))
    parser.add_argument("--rerun", action="store_true", help="recompute results that are already cached")
    parser.add_argument("--remeasure", action="store_true",
                        help="measure the machine-dependent tables (throughput, speed) anew instead of reading the "
                             "committed ones")
    parser.add_argument("--only", nargs="*", default=None, help="notebook numbers or names (default: all)")
    parser.add_argument("--set", nargs="*", default=[], metavar="NAME=JSON", help="further notebook parameters")
    args = parser.parse_args(argv)
    import papermill

    try:
        extra = parse_settings(args.set, NOT_TEXT)
        notebooks = [_find(n) for n in args.only] if args.only else notebook_paths()
    except ValueError as error:
        parser.error(str(error))  # the usage and the message, no traceback
    for path in notebooks:
        parameters = dict(extra)
        declared = papermill.inspect_notebook(str(path))
        if args.rerun and "rerun" in declared:
            parameters["rerun"] = True
        if args.remeasure and "remeasure" in declared:
            parameters["remeasure"] = True
        print(f"running {path.name} (profile {args.profile})", flush=True)
        output = run_notebook(path, profile=args.profile, **parameters)
        print(f"  executed copy: {output}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
