"""The package's shape: layers whose imports point one way, and the public names that map onto them.

The import graph is read from the source (``tools/structure_report.py``, ``ast``), imports inside
functions included; the other figures of that report (function lengths, the share of typed errors,
repeated code) are checked by running it in CI.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("structure_report", ROOT / "tools" / "structure_report.py")
structure = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(structure)


@pytest.fixture(scope="module")
def graph():
    return structure.imports(structure.modules())


@pytest.mark.slow
def test_every_module_is_in_a_layer(graph):
    for module in graph:
        structure.layer_of(module)  # raises SystemExit naming a module in no layer


def test_the_import_graph_has_no_cycle(graph):
    assert structure.cycles(graph) == []


def test_no_module_imports_a_higher_or_sibling_layer(graph):
    assert structure.upward(graph) == []


def test_the_graph_sees_imports_inside_functions(graph):
    # robot.fk imports the compiled API inside the method (numba on first use).
    assert "chasles._compiled.api" in graph["chasles.model.robot"]
    assert "chasles.scenario.build" in graph["chasles.scenario.precheck"]


def test_the_report_finds_a_planted_cycle_and_an_upward_import(tmp_path):
    pkg = tmp_path / "chasles"
    (pkg / "model").mkdir(parents=True)
    (pkg / "control").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "model" / "__init__.py").write_text("")
    (pkg / "control" / "__init__.py").write_text("")
    (pkg / "model" / "a.py").write_text("def f():\n    from ..control import b\n")
    (pkg / "control" / "b.py").write_text("from ..model import a\n")
    g = structure.imports(structure.modules(tmp_path))
    assert structure.cycles(g) == [["chasles.control.b", "chasles.model.a"]]
    assert structure.upward(g) == [("chasles.model.a", "chasles.control.b")]


@pytest.mark.parametrize(
    ("short", "layered"),
    [
        ("chasles.paths", "chasles.motion"),
        ("chasles.sequence", "chasles.motion"),
        ("chasles.gcode", "chasles.motion.gcode"),
        ("chasles.models", "chasles.model.library"),
        ("chasles.models.franka_fr3", "chasles.model.library.franka_fr3"),
        ("chasles.urdf", "chasles.model.urdf"),
        ("chasles.dynamics", "chasles.algorithms.dynamics"),
        ("chasles.geometry", "chasles.algorithms.geometry"),
        ("chasles.ik", "chasles.algorithms.ik"),
        ("chasles.plants", "chasles.sim.plants"),
        ("chasles.plants.rigid_body", "chasles.sim.plants.rigid_body"),
        ("chasles.metrics", "chasles.sim.metrics"),
        ("chasles.identify", "chasles.sim.identify"),
        ("chasles.control.task", "chasles.algorithms.task"),
        ("chasles.build", "chasles.scenario.build"),
        ("chasles.robots.franka", "chasles.hardware.franka"),
    ],
)
def test_a_short_name_is_the_module_of_its_layer(short, layered):
    module = importlib.import_module(short)
    assert module is importlib.import_module(layered)
    assert module.__spec__.name == layered == module.__name__  # relative imports and pickling by the real name


@pytest.mark.slow
def test_a_short_name_imports_without_an_import_warning():
    code = (
        "import warnings; warnings.simplefilter('error'); from chasles.plants import MujocoPlant; import chasles.gcode"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_short_names_work_as_attributes_and_in_from_imports():
    import chasles
    from chasles.models import puma560
    from chasles.paths import helix, sequence

    assert chasles.paths.helix is helix and chasles.paths.sequence is sequence
    assert chasles.models.puma560 is puma560
    assert set(chasles.__all__) <= set(dir(chasles))
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        chasles.nonesuch  # noqa: B018


def test_the_simulate_function_is_not_shadowed_by_its_module():
    import chasles
    import chasles.sim.closed_loop

    assert callable(chasles.simulate) and chasles.simulate is chasles.sim.closed_loop.simulate


@pytest.mark.slow
def test_import_chasles_stays_light():
    code = (
        "import sys, chasles; print(sorted(m for m in ('numba', 'scipy', 'matplotlib', 'mujoco') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def _public_definitions(tree):
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("_"):
            yield node.name
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name) and target.id.isupper() and not target.id.startswith("_"):
                    yield target.id


def _declared_all(name):
    """The module's ``__all__`` as it is at run time (a package may build it from its modules'), or None."""
    names = getattr(importlib.import_module(name), "__all__", None)
    return None if names is None else set(names)


@pytest.mark.slow
def test_every_public_module_lists_its_public_names_in_all():
    missing = {}
    for name, path in structure.modules().items():
        if any(part.startswith("_") for part in name.split(".")[1:]) or name in ("chasles.cli",):
            continue  # private modules; the command line's functions are its subcommands
        tree = ast.parse(path.read_text(encoding="utf-8"))
        defined = list(_public_definitions(tree))
        declared = _declared_all(name)
        left = [d for d in defined if declared is None or d not in declared]
        if left:
            missing[name] = left
    assert missing == {}


def test_no_module_is_shadowed_by_a_name_of_its_package():
    shadowed = []
    for name in structure.modules():
        parent, _, leaf = name.rpartition(".")
        if not parent or leaf == "__main__":
            continue
        module = importlib.import_module(name)
        if getattr(importlib.import_module(parent), leaf) is not module:
            shadowed.append(name)
    assert shadowed == []
