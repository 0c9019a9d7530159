"""The package's shape: layers import one way, no cycles, no module past 400 lines, lint clean."""

import ast
import io
import re
import subprocess
import sys
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "rise_arm"
# Lower layers first; a module may import its own layer and the ones below it.
LAYERS = {"model": 0, "control": 1, "sim": 1, "viz": 1, "experiment": 2, "cli": 3}
MAX_LINES = 400


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """rise_arm modules imported anywhere in ``path``, function-level imports included."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            found |= {target} | {f"{target}.{alias.name}" for alias in node.names}
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return {m for m in found if m.startswith("rise_arm")}


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}
GRAPH = {m: {d for d in imports(p) if d in MODULES and d != m} for m, p in MODULES.items()}


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else ""


def test_layers_import_one_way():
    """No module imports a layer above its own; control/ imports nothing of sim, viz, experiment or cli."""
    upward = [
        (m, d)
        for m, deps in GRAPH.items()
        for d in deps
        if layer(m) in LAYERS and layer(d) in LAYERS and LAYERS[layer(d)] > LAYERS[layer(m)]
    ]
    sideways = [
        (m, d)
        for m, deps in GRAPH.items()
        for d in deps
        if layer(m) == "control" and layer(d) not in ("", "model", "control")
    ]
    assert upward == [] and sideways == []


def test_the_model_runs_no_law_and_the_law_asks_its_reference_by_protocol():
    """No module under model/ imports control/; control/ imports nothing of the desired regressor's modules."""
    model_to_control = [
        (m, d) for m, deps in GRAPH.items() for d in deps if layer(m) == "model" and layer(d) == "control"
    ]
    control_to_desired = [
        (m, d)
        for m, deps in GRAPH.items()
        for d in deps
        if layer(m) == "control" and d.startswith("rise_arm.model.desired")
    ]
    assert model_to_control == [] and control_to_desired == []


def test_the_law_and_its_layout_are_defined_in_control_law_only():
    """rise_law, rise_step, JointRow and ParameterRow are defined in rise_arm/control/law.py and nowhere else."""
    defined = {}
    for module, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and node.name in (
                "rise_law",
                "rise_step",
                "JointRow",
                "ParameterRow",
            ):
                defined.setdefault(node.name, []).append(module)
    assert defined == {name: ["rise_arm.control.law"] for name in ("JointRow", "ParameterRow", "rise_law", "rise_step")}


def test_no_import_cycle():
    """Imports between modules form no cycle (a package's __init__ re-exporting its members is not one)."""
    inits = {module_name(p) for p in PACKAGE.rglob("__init__.py")}
    graph = {m: deps - inits for m, deps in GRAPH.items() if m not in inits}
    state, cycles = {}, []

    def visit(module, path):
        state[module] = "open"
        for dep in sorted(graph.get(module, ())):
            if state.get(dep) == "open":
                cycles.append(path[path.index(dep) :] + [dep])
            elif dep not in state:
                visit(dep, path + [dep])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert cycles == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_is_short(module):
    """Every module of the package stays within 400 lines."""
    assert len(MODULES[module].read_text(encoding="utf-8").splitlines()) <= MAX_LINES


def test_lint_and_format_are_clean():
    """ruff finds nothing to report or reformat in the repository."""
    for command in (["check", "."], ["format", "--check", "."]):
        done = subprocess.run([sys.executable, "-m", "ruff", *command], cwd=ROOT, capture_output=True, text=True)
        assert done.returncode == 0, done.stdout + done.stderr


def _docstrings_and_comments(source: str):
    """``(line, text)`` of every comment and string statement (docstrings, attribute docstrings) of ``source``."""
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT:
            yield token.start[0], token.string
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            yield node.lineno, node.value.value


def test_no_docstring_or_comment_names_a_corpus_robot():
    """Docstrings and comments state contracts: no robot of example-robot-data's corpus is named in them.

    Two-character names (a1, g1, ...) are symbols of the code too, and a few names are English words; both are
    left out of the search. Measured behaviour of particular robots belongs in docs/design-notes.md.
    """
    from rise_arm.model.robot import known_robots

    words = {"human", "quadruped", "bolt", "iris", "hector", "alexander", "disc"}
    names = sorted((n for n in known_robots() if len(n) > 2 and n not in words), key=len, reverse=True)
    assert "panda" in names and "so101" in names
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, names)) + r")\b", re.IGNORECASE)
    hits = [
        f"{path.relative_to(ROOT)}:{line}: {match[0]}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for line, text in _docstrings_and_comments(path.read_text(encoding="utf-8"))
        for match in pattern.finditer(text)
    ]
    assert hits == []


def test_every_subpackage_is_installed():
    """pyproject.toml lists every package of rise_arm: an editable install finds a missing one, a wheel does not."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:
        import tomli as tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["packages"])
    found = {module_name(path) for path in PACKAGE.rglob("__init__.py")}
    assert found - listed == set()
