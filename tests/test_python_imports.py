"""The Python package's modules import one another in one direction: no circle, counting
the imports inside functions too (a lazy import hides a circle from Python, not from the
reader)."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "tools" / "python" / "evsim"


def imports_of(path: Path) -> set:
    """The package's own modules that `path` imports, anywhere in it."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                found.add(node.module.split(".")[0])
            else:  # from . import harness
                found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("evsim."):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found.update(a.name.split(".")[1] for a in node.names if a.name.startswith("evsim."))
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant)
              and str(node.args[0].value).startswith("evsim.")):
            found.add(node.args[0].value.split(".")[1])
    return found


def test_the_package_has_no_import_circle():
    modules = {p.stem: imports_of(p) for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert {"api", "harness", "result", "study"} <= modules.keys(), sorted(modules)
    for name, deps in modules.items():
        assert deps <= modules.keys() | {"__init__"}, f"{name} imports {deps - modules.keys()}"
    # depth-first search; a module met again on the current path closes a circle
    state = {}

    def visit(name, path):
        if state.get(name) == "done":
            return
        assert state.get(name) != "open", f"import circle: {' -> '.join(path + [name])}"
        state[name] = "open"
        for dep in sorted(modules[name]):
            visit(dep, path + [name])
        state[name] = "done"

    for name in sorted(modules):
        visit(name, [])


def test_the_circle_check_sees_a_lazy_import(tmp_path):
    (tmp_path / "a.py").write_text("def f():\n    from .b import g\n")
    (tmp_path / "b.py").write_text("from . import a\nimport importlib\nimportlib.import_module('evsim.c')\n")
    assert imports_of(tmp_path / "a.py") == {"b"}
    assert imports_of(tmp_path / "b.py") == {"a", "c"}
