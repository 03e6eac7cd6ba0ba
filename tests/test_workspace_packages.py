"""Every workspace package is well formed and every console script points at a real main()."""

import ast
import importlib
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PACKAGES = sorted(p.parent for p in SRC.glob("*/package.xml"))
PYTHON_PACKAGES = [p for p in PACKAGES if (p / "setup.py").exists()]


def test_expected_packages_present():
    names = {p.name for p in PACKAGES}
    assert {"ubot5_sim", "ubot5_driver", "ubot5_force", "ubot5_planner", "ubot5_grasp",
            "ubot5_interfaces", "ubot5_description"} <= names


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.name)
def test_package_xml_format_3_with_valid_maintainer(package):
    root = ET.parse(package / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == package.name
    email = root.find("maintainer").get("email")
    assert re.fullmatch(r"[^@\s]+@[^@\s]+\.[a-z]+", email), email
    build_type = root.find("export/build_type").text
    expected = "ament_cmake" if (package / "CMakeLists.txt").exists() else "ament_python"
    assert build_type == expected


def _console_scripts(setup_py: Path) -> list[str]:
    tree = ast.parse(setup_py.read_text())
    scripts = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    scripts += [elt.value for elt in value.elts]
    return scripts


@pytest.mark.parametrize("package", PYTHON_PACKAGES, ids=lambda p: p.name)
def test_console_scripts_resolve_to_callables(package):
    assert (package / "resource" / package.name).exists()
    assert (package / "setup.cfg").read_text().count(f"$base/lib/{package.name}") == 2
    for entry in _console_scripts(package / "setup.py"):
        name, target = (s.strip() for s in entry.split("="))
        module_name, function = target.split(":")
        module = importlib.import_module(module_name)
        assert callable(getattr(module, function)), f"{package.name}: {name} -> {target}"


def _workspace_imports(files) -> set[str]:
    """The workspace packages (ubot5_*) that Python files import."""
    names = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    return {n for n in names if n in {p.name for p in PACKAGES}}


def _declared(package: Path, *tags: str) -> set[str]:
    root = ET.parse(package / "package.xml").getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


@pytest.mark.parametrize("package", PYTHON_PACKAGES, ids=lambda p: p.name)
def test_workspace_imports_are_declared_dependencies(package):
    """A package's code imports only the workspace packages its package.xml names (so a stock
    install with rosdep / colcon gets them), and its tests those or its test_depends."""
    code = [p for p in (package / package.name).rglob("*.py")]
    tests = list((package / "test").rglob("*.py")) if (package / "test").is_dir() else []
    run = _declared(package, "exec_depend", "depend")
    missing = _workspace_imports(code) - run - {package.name}
    assert not missing, f"{package.name} imports {sorted(missing)} without an exec_depend"
    missing = _workspace_imports(tests) - run - _declared(package, "test_depend") - {package.name}
    assert not missing, f"{package.name}'s tests import {sorted(missing)} without a test_depend"


def test_workspace_dependencies_have_no_cycle():
    """colcon orders packages by their dependencies: a cycle cannot be built."""
    graph = {p.name: _declared(p, "exec_depend", "depend", "build_depend") & {
        q.name for q in PACKAGES} for p in PACKAGES}
    visiting, done = set(), set()

    def visit(name, path):
        if name in done:
            return
        assert name not in visiting, "dependency cycle: " + " -> ".join(path + [name])
        visiting.add(name)
        for dependency in sorted(graph[name]):
            visit(dependency, path + [name])
        visiting.discard(name)
        done.add(name)

    for name in sorted(graph):
        visit(name, [])
