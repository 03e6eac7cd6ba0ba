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
