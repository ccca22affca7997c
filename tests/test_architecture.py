"""The package's module graph (``scripts/module_graph.py``, an ``ast`` scan): no import cycle,
imports only down the layers, no private name imported from another module."""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load_module_graph():
    path = ROOT / "scripts" / "module_graph.py"
    spec = importlib.util.spec_from_file_location("module_graph", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["module_graph"] = module
    spec.loader.exec_module(module)
    return module


graph_tools = _load_module_graph()


@pytest.fixture(scope="module")
def scanned():
    return graph_tools.scan(ROOT)


def test_no_import_cycle(scanned):
    graph, _ = scanned
    assert graph_tools.cycles(graph) == []


def test_imports_go_down_the_layers(scanned):
    graph, _ = scanned
    assert graph_tools.upward(graph) == []


def test_no_private_name_imported_across_modules(scanned):
    _, private = scanned
    assert private == []


def test_every_module_has_a_layer(scanned):
    graph, _ = scanned
    for module in graph:
        graph_tools.layer(module)  # raises for a module of no layer


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = tmp_path / "fenics_kl" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_the_scan_sees_cycles_upward_and_private_imports(tmp_path):
    """The checks above can fail: a made-up package with each defect."""
    root = _package(tmp_path, {
        "__init__.py": "",
        "kinematics.py": "from fenics_kl.terms.elastic import _helper\n",
        "terms/__init__.py": "",
        "terms/elastic.py": "def f():\n    from fenics_kl import kinematics\n",
    })
    graph, private = graph_tools.scan(root)
    assert graph_tools.cycles(graph) == [["fenics_kl.kinematics", "fenics_kl.terms.elastic"]]
    assert graph_tools.upward(graph) == [("fenics_kl.kinematics", "fenics_kl.terms.elastic")]
    assert private == [("fenics_kl.kinematics", "fenics_kl.terms.elastic", "_helper")]


def test_only_the_problem_sets_the_models_state():
    """No module but models/problem.py itself puts a state into the model's shared ``u``
    (``set_state``): solvers, probes, fields and the harmonic check are given the state."""
    callers = []
    for name, path in graph_tools.modules(ROOT).items():
        if name == "fenics_kl.models.problem":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in ("set_state", "state_vector"):
                callers.append((name, node.lineno))
    assert callers == []


def test_the_shell_and_the_toy_truss_implement_the_problem_protocol():
    from _toy_truss import TwoBarTruss

    from fenics_kl.models.problem import ShellProblem
    from fenics_kl.solvers.protocol import Problem

    assert isinstance(TwoBarTruss(), Problem)
    members = [m for m in dir(Problem) if not m.startswith("_")]
    assert all(hasattr(ShellProblem, m) for m in members if m != "linear"), members
