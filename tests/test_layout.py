"""The package's shape (issue 17): imports point down, no cycles, small modules and functions.

Read from the source files (nothing is imported, so nothing compiles): every ``import`` in
every module, the function-level ones included, resolved to the gyrowave module it names.
"""

from __future__ import annotations

import ast
import importlib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "gyrowave"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100
# a stated reason beside a long function (on its def line or the line above) or at the top
# of a long module: "# long: <reason>"
REASON = "# long:"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = _modules()


def _package(name: str) -> str:
    return name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]


def _imports(name: str) -> list[tuple[str, str, int]]:
    """(module imported, name taken from it or '', line) for every import in module `name`."""
    tree = ast.parse(MODULES[name].read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, "", node.lineno) for a in node.names if a.name.startswith("gyrowave")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package(name).split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("gyrowave"):
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                if sub in MODULES:  # `from . import config`: the module itself
                    out.append((sub, "", node.lineno))
                else:
                    out.append((mod, a.name, node.lineno))
    return [(m, n, line) for m, n, line in out if m in MODULES]


def _graph() -> dict[str, set[str]]:
    return {m: {t for t, _, _ in _imports(m) if t != m} for m in MODULES}


def test_no_import_cycle_function_level_imports_included():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            # a submodule's package is imported before it anyway: a package importing its
            # own submodules is not a cycle through them
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_module_imports_another_modules_private_name():
    bad = []
    for m in MODULES:
        tree = ast.parse(MODULES[m].read_text())
        aliases = set()
        for t, n, line in _imports(m):
            if n.startswith("_") and not n.startswith("__") and t != m:
                bad.append(f"{m}:{line} imports {t}.{n}")
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for a in node.names:
                    aliases.add(a.asname or a.name.split(".")[0])
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                target = node.value.id
                if any(t.endswith("." + target) or t == target for t, _, _ in _imports(m)):
                    bad.append(f"{m}:{node.lineno} uses {target}.{node.attr}")
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_no_module_over_600_lines_and_no_function_over_100_without_a_reason():
    bad = []
    for m, path in MODULES.items():
        lines = path.read_text().splitlines()
        if len(lines) > MAX_MODULE_LINES and not any(REASON in x for x in lines[:40]):
            bad.append(f"{m}: {len(lines)} lines")
        for node in ast.walk(ast.parse("\n".join(lines))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                first = node.decorator_list[0].lineno if node.decorator_list else node.lineno
                near = lines[max(first - 2, 0): node.lineno]
                if n > MAX_FUNCTION_LINES and not any(REASON in x for x in near):
                    bad.append(f"{m}.{node.name} (line {node.lineno}): {n} lines")
    assert not bad, "too long, with no stated reason:\n" + "\n".join(bad)


def test_every_moved_module_path_still_imports_the_same_module_with_a_warning():
    from gyrowave import _moved

    for old, new in _moved.MOVED.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            import sys

            sys.modules.pop(old, None)
            got = importlib.import_module(old)
        assert got is importlib.import_module(new), old
        assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message)
                   for w in caught), old


@pytest.mark.parametrize("old", ["gyrowave.no_such_module"])
def test_an_unknown_module_path_still_fails(old):
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module(old)


def test_the_readme_package_map_matches_the_tree():
    """Every module appears in the README's package map, in its folder's row, and every
    module the map names exists."""
    import re

    text = (ROOT.parent / "README.md").read_text()
    table = text.split("## Package map", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|")[1:3] for line in table.splitlines() if line.startswith("| `")]
    mapped: dict[str, set[str]] = {"": set()}
    for first, idea in rows:
        folder = re.fullmatch(r"\s*`(\w+)/`\s*", first)
        names = set(re.findall(r"`(\w+\.py)`", first + idea))
        if folder:
            mapped.setdefault(folder.group(1), set()).update(names)
        else:
            mapped[""].update(n for n in re.findall(r"`(?:gyrowave/)?(\w+\.py)`", first))
    tree: dict[str, set[str]] = {}
    for path in ROOT.rglob("*.py"):
        folder = path.parent.relative_to(ROOT).as_posix()
        folder = "" if folder == "." else folder
        if path.name != "__init__.py" or folder == "":
            tree.setdefault(folder, set()).add(path.name)
    assert mapped == tree
