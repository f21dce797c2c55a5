"""The house's shape (docs/design.md §1): each layer imports only from the layers below it, no module
imports itself back through others, no file outgrows 500 lines, and the top floor stays small.

Read from the source with :mod:`ast` (every import, at module level or inside a function), so the
test fails the moment an edit adds an upward import, whether or not it runs here.
"""

from __future__ import annotations

import ast
from pathlib import Path

from reacher import paths
from reacher.registry import ENVIRONMENTS

PACKAGE = paths.ROOT / "reacher"
LAYERS = [
    ("reacher.paths", "reacher.device", "reacher.profiles"),
    ("reacher.envs",),
    ("reacher.registry",),
    ("reacher.simulation",),
    ("reacher.learning",),
    ("reacher.representations",),
    ("reacher.experiments",),
    ("reacher.reporting",),
    ("reacher.server", "reacher"),  # the entry point and the package face (whose names load lazily)
]


def module_name(path: Path) -> str:
    parts = path.relative_to(paths.ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer(module: str) -> int:
    """The index of ``module``'s layer: the most specific prefix that names one."""
    best, length = None, -1
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > length:
                best, length = index, len(prefix)
    assert best is not None, f"{module} is in no layer of {LAYERS}"
    return best


def imports_of(path: Path, modules: set[str]) -> set[str]:
    """The package's modules that ``path`` imports (``from a.b import c`` counts as ``a.b.c`` where that
    is a module, else as ``a.b``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name.split(".")[0] == "reacher"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "reacher":
            for alias in node.names:
                child = f"{node.module}.{alias.name}"
                found.add(child if child in modules else node.module)
    return found


def graph() -> dict[str, set[str]]:
    files = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    edges = {name: imports_of(path, set(files)) - {name} for name, path in files.items()}
    # a registered entry point is imported by whoever makes the environment: an edge of the registry
    edges["reacher.registry"] |= {spec[key].split(":")[0] for spec in ENVIRONMENTS.values()
                                  for key in ("entry_point", "vector_entry_point") if key in spec}
    return edges


def test_every_import_goes_down_or_sideways_and_the_registry_registers_only_the_environments_layer():
    upward = [f"{a} (layer {layer(a)}) imports {b} (layer {layer(b)})"
              for a, targets in graph().items() for b in targets if layer(b) > layer(a)
              and not (a == "reacher.registry" and b.startswith("reacher.representations."))]
    assert not upward, "\n".join(upward)


def test_no_import_circle():
    edges = graph()
    circles, state = [], {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = "open"
        for target in sorted(edges.get(node, ())):
            if state.get(target) == "open":
                circles.append(" -> ".join(stack[stack.index(target):] + [node, target]))
            elif target not in state:
                visit(target, stack + [node])
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    assert not circles, "\n".join(circles)


def test_no_module_above_500_lines_and_at_most_8_on_the_top_floor():
    long = {str(p.relative_to(paths.ROOT)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(top) <= 8, top


def test_importing_the_package_imports_none_of_its_layers():
    import subprocess
    import sys

    loaded = subprocess.run([sys.executable, "-c", "import sys, reacher; print(sorted(m for m in sys.modules if "
                             "m.startswith('reacher.')))"], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]", loaded
