"""The package layout is the pipeline: each stage imports only earlier stages and the shared
utilities, and no module imports itself back through others (no cycles)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Folder of each part of the ``dancebench`` package.
FOLDERS = {"dancebench": ROOT / "core", "dancebench.backends": ROOT / "backends",
           "dancebench.robots": ROOT / "robots"}  # fmt: skip
#: Stages in pipeline order (README "Layout"); a module may import its own stage and lower ones.
STAGES = (
    ("common", "data", ""),
    ("schemas",),
    ("robots",),
    ("backends",),
    ("mocap",),
    ("meter",),
    ("keyposes",),
    ("retarget",),
    ("refine",),
    ("humanoid",),
    ("stepping",),
    ("measures",),
    ("run",),
    ("golden",),
    ("report",),
    ("sweep",),
    ("commands", "cli", "__main__", "api"),
)
RANK = {name: rank for rank, names in enumerate(STAGES) for name in names}


def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file."""
    found = {}
    for package, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            if parts[0] in ("backends", "robots") and package == "dancebench":
                continue  # not inside core/
            name = ".".join((package, *parts)).removesuffix(".__init__")
            found[name] = path
    return found


def _nodes(tree: ast.AST):
    """Every node of ``tree`` but those inside a module-level ``__getattr__``: a lazy
    re-export (the package root's of the Python API, :mod:`dancebench.api`) makes no module
    depend on what it names until a user asks for it."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            continue
        yield node
        yield from ast.walk(node) if not isinstance(node, ast.FunctionDef) else _walk(node)


def _walk(node: ast.AST):
    for child in ast.iter_child_nodes(node):
        yield child
        yield from _walk(child)


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package modules ``name`` imports (anywhere in the file, lazily or not, but for a
    module-level ``__getattr__``'s re-exports: :func:`_nodes`)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in _nodes(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            targets = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def graph() -> dict[str, set[str]]:
    found = modules()
    return {name: imports(name, path, set(found)) for name, path in found.items()}


def test_every_module_belongs_to_a_known_stage():
    unknown = sorted(m for m in modules() if stage(m) not in RANK)
    assert not unknown, f"modules outside the declared stages: {unknown}"


def test_each_stage_imports_only_earlier_stages():
    wrong = []
    for module, targets in graph().items():
        for target in targets:
            if RANK[stage(target)] > RANK[stage(module)]:
                wrong.append(f"{module} -> {target}")
    assert not wrong, "later stages imported:\n" + "\n".join(sorted(wrong))


def test_no_import_cycles():
    edges = graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for target in sorted(edges.get(node, ())):
            if target in edges and target.startswith(node + "."):
                continue  # a package importing its own submodules is not a cycle
            if state.get(target) == 1:
                cycles.append(path[path.index(target):] + [target])
            elif target not in state:
                visit(target, path + [target])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_layout_check_sees_a_backward_import(tmp_path):
    """The checker itself: a retarget module importing the report is caught."""
    path = tmp_path / "bad.py"
    path.write_text("from dancebench.report import write_report\n")
    found = imports("dancebench.retarget.bad", path, set(modules()))
    assert "dancebench.report" in found
    assert RANK[stage("dancebench.report")] > RANK[stage("dancebench.retarget.bad")]


def test_nothing_imports_the_folders_by_their_own_names():
    """``core``, ``backends`` and ``robots`` are folders, not packages anyone imports: from the
    repository root they would load a second copy of the code beside ``dancebench``."""
    offenders = []
    for folder in ("core", "backends", "robots", "tests", "bench"):
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                    names = [node.module]
                names += [a.args[0].value for a in [node] if isinstance(a, ast.Call)
                          and getattr(a.func, "attr", "") == "importorskip"
                          and a.args and isinstance(a.args[0], ast.Constant)]  # fmt: skip
                for name in names:
                    if str(name).split(".")[0] in ("core", "backends", "robots"):
                        offenders.append(f"{path.relative_to(ROOT)}: {name}")
    assert not offenders, "\n".join(offenders)


def test_a_lazy_import_counts_but_a_module_getattr_reexport_does_not(tmp_path):
    path = tmp_path / "lazy.py"
    path.write_text("def f():\n    from dancebench.report import write_report\n\n\n"
                    "def __getattr__(name):\n    from dancebench import api\n"
                    "    return getattr(api, name)\n")  # fmt: skip
    found = imports("dancebench.retarget.lazy", path, set(modules()))
    assert "dancebench.report" in found and "dancebench.api" not in found
