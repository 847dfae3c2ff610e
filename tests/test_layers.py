"""The package's import structure (docs/architecture.md, "Layers"): every module imports only
from its own layer or below, and no modules import each other in a circle. Imports inside
functions count: a deferred import is still a dependency; type-checking-only ones do not."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "lunar_exp"

# Top-level module or subpackage -> layer; a module may import only from layers <= its own.
LAYERS = {
    "config": 0, "seeding": 0, "jsonio": 0, "rundir": 0, "results": 0,
    "sim": 1,
    "task": 2,
    "envs": 3,
    "analysis": 4, "rl": 4, "video": 4,
    "validate": 5, "cli": 5, "evaluate": 5, "train": 5, "report": 5, "view": 5, "api": 5,
    "study": 5,
    "__init__": 6,
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def is_module(name: str) -> bool:
    p = PACKAGE.parent / name.replace(".", "/")
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def _nodes(tree):
    """Every node, skipping `if TYPE_CHECKING:` blocks (annotations only, never run)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                yield child
                yield from _nodes(child)
            continue
        yield node
        yield from _nodes(node)


def imports(path: Path) -> set[str]:
    """The lunar_exp modules `path` imports (`from pkg import mod` counts as pkg.mod)."""
    out = set()
    for node in _nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] == "lunar_exp":
            subs = [f"{node.module}.{a.name}" for a in node.names]
            found = [s for s in subs if is_module(s)]
            out.update(found)
            if len(found) < len(subs):
                out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] == "lunar_exp")
    return out


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports(p) for p in PACKAGE.rglob("*.py")}


def layer(module: str) -> int:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    assert top in LAYERS, f"{module}: not in tests/test_layers.LAYERS; give it a layer"
    return LAYERS[top]


def test_no_module_imports_from_a_higher_layer():
    upward = sorted(f"{m} -> {d}" for m, deps in graph().items() for d in deps
                    if d != "lunar_exp" and layer(d) > layer(m))
    assert not upward, "imports from a higher layer:\n" + "\n".join(upward)


def test_sim_imports_nothing_from_the_task_and_the_task_nothing_above_it():
    for m, deps in graph().items():
        if m.startswith(("lunar_exp.sim", "lunar_exp.task")):
            bad = [d for d in deps if layer(d) > layer(m) or (m.startswith("lunar_exp.sim")
                                                                and d.startswith("lunar_exp.task"))]
            assert not bad, f"{m} imports {bad}"


def test_no_import_circle():
    g = graph()
    state: dict[str, int] = {}          # 1: on the current path, 2: done

    def visit(m, path):
        state[m] = 1
        for d in sorted(g.get(m, ())):
            if d == m or d not in g:
                continue
            if state.get(d) == 1:
                cycle = path[path.index(d):] + [d]
                raise AssertionError("import circle: " + " -> ".join(cycle))
            if d not in state:
                visit(d, path + [d])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])


def test_the_checker_sees_a_circle_and_an_upward_import(tmp_path, monkeypatch):
    """The rules above would catch what they forbid (a check that cannot fail proves nothing)."""
    pkg = tmp_path / "lunar_exp"
    (pkg / "sim").mkdir(parents=True)
    (pkg / "task").mkdir()
    for d in (pkg, pkg / "sim", pkg / "task"):
        (d / "__init__.py").write_text("")
    (pkg / "sim" / "a.py").write_text("from lunar_exp.task import b\n")
    (pkg / "task" / "b.py").write_text("def f():\n    from lunar_exp.sim import a\n")
    monkeypatch.setattr(__import__(__name__), "PACKAGE", pkg)
    import pytest

    with pytest.raises(AssertionError, match="higher layer"):
        test_no_module_imports_from_a_higher_layer()
    with pytest.raises(AssertionError, match="circle"):
        test_no_import_circle()
