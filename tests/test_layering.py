"""The layout's promises, read from the import statements (the stdlib ast): the core imports nothing above
it, and no module imports itself back through others (no import cycle), lazy imports inside functions
included."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "degcli"


def _module(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports() -> dict[str, set[str]]:
    """Every degcli module and the degcli modules it imports, anywhere in it."""
    modules = {_module(p): p for p in PACKAGE.rglob("*.py")}
    out = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names if a.name.startswith("degcli")}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not target.startswith("degcli"):
                    continue
                for a in node.names:  # "from . import x" may name a module
                    sub = f"{target}.{a.name}"
                    found.add(sub if sub in modules else target)
        out[name] = {m for m in found if m in modules and m != name}
    return out


def test_the_core_imports_nothing_above_it():
    above = {m: sorted(x for x in deps if not x.startswith("degcli.core"))
             for m, deps in _imports().items() if m.startswith("degcli.core")}
    assert {m: d for m, d in above.items() if d} == {}


def test_no_module_is_imported_back_through_others():
    graph = _imports()
    # a package's __init__ that re-exports its modules is not a cycle of theirs
    graph = {m: {d for d in deps if not m.startswith(d + ".")} for m, deps in graph.items()}
    cycles = []
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert cycles == []


def _message_strings(path: Path):
    """The string constants of a module that are not docstrings (messages, labels), with their line."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            yield node.lineno, node.value


def test_no_library_message_names_a_command_line_option():
    """The library names its parameters (``errors.Words``); only the command line words them as options."""
    import re

    flag = re.compile(r"(^|[\s(\"'`])--[a-z]")
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if "cli" in path.relative_to(PACKAGE).parts:
            continue
        found += [f"{path.relative_to(PACKAGE.parent)}:{line}: {text!r}" for line, text in _message_strings(path)
                  if flag.search(text)]
    assert found == []


#: the core modules presentation may read: results (the cycles), the paths and limit curves mapped into the
#: planes the figures draw, and the verdict (one function decides "within limits"); the state functions
#: (membrane, limits, legs, rate, margins, kinematics, materials, ...) are not among them
PRESENTATION_MAY_READ = {"degcli.core", "degcli.core.cycles", "degcli.core.cycles.base", "degcli.core.planes",
                         "degcli.core.verdict", "degcli.core.analysis"}
#: besides presentation, the modules of the public API the command line is a shell over
PUBLIC_API = {"degcli", "degcli.api", "degcli.fitting", "degcli.errors", "degcli.design", "degcli.sweeping"}


def test_presentation_imports_results_and_formatting_only():
    found = {m: sorted(d for d in deps if d.startswith("degcli.core") and d not in PRESENTATION_MAY_READ)
             for m, deps in _imports().items() if m.startswith("degcli.present")}
    assert {m: d for m, d in found.items() if d} == {}


def test_the_command_line_imports_the_public_api_and_presentation_only():
    found = {m: sorted(d for d in deps if not (d.startswith(("degcli.cli", "degcli.present")) or d in PUBLIC_API))
             for m, deps in _imports().items() if m.startswith("degcli.cli")}
    assert {m: d for m, d in found.items() if d} == {}


def test_the_command_line_imports_no_private_name():
    found = []
    for path in sorted((PACKAGE / "cli").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:  # from the library, not from the cli itself
                found += [f"{path.name}: {a.name}" for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
    assert found == []
