"""The package graph runs one way and every import is declared (docs/design.md, "Layout").

Every module of every package (the Python package and its launch files) is parsed; each
import must name the package itself, the standard library, or a dependency declared in its
package.xml; the declared hylos_* dependencies must form the documented acyclic graph.
"""

import ast
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / 'package.xml').is_file())
# Python import name -> the rosdep key a package.xml declares for it.
THIRD_PARTY = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'mcap': 'python3-mcap', 'mcap_ros2': 'python3-mcap-ros2', 'pybullet': 'python3-pybullet',
    'pybullet_utils': 'python3-pybullet', 'PIL': 'python3-pil', 'pyarrow': 'python3-pyarrow',
    'ray': 'python3-ray', 'imageio': 'python3-imageio', 'foxglove': 'python3-foxglove-sdk',
    'rosbags': 'python3-rosbags',
}
# The documented graph: who may depend on whom (bottom first).
ALLOWED = {
    'tf2_msgs': set(),   # generated where /opt/ros/jazzy is missing (scripts/setup.sh)
    'hylos_description': set(),
    'hylos_common': {'hylos_description'},
    'hylos_posture': {'hylos_description', 'hylos_common'},
    'hylos_sim_bridge': {'hylos_description', 'hylos_common'},
    'hylos_bringup': {'hylos_description', 'hylos_common', 'hylos_posture',
                      'hylos_sim_bridge'},
}


def _declared(package: str) -> set[str]:
    root = ElementTree.parse(SRC / package / 'package.xml').getroot()
    tags = ('depend', 'exec_depend', 'build_depend', 'build_export_depend')
    return {element.text.strip() for tag in tags for element in root.iter(tag)}


def _imports(package: str) -> dict[str, set[str]]:
    """Top-level imported names -> the files importing them."""
    files = list((SRC / package / package).rglob('*.py'))
    files += list((SRC / package / 'launch').glob('*.py'))
    found = {}
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split('.')[0], set()).add(path.name)
    return found


def _key(name: str) -> str:
    return THIRD_PARTY.get(name, name)


def test_every_package_is_known():
    assert set(PACKAGES) == set(ALLOWED)


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_declared(package):
    declared = _declared(package)
    missing = {}
    for name, files in _imports(package).items():
        if name == package or name in sys.stdlib_module_names:
            continue
        if _key(name) not in declared:
            missing[_key(name)] = sorted(files)
    assert not missing, f'{package}/package.xml does not declare {missing}'


@pytest.mark.parametrize('package', PACKAGES)
def test_dependencies_follow_the_documented_graph(package):
    own = {d for d in _declared(package) if d.startswith('hylos_')}
    assert own <= ALLOWED[package], f'{package} depends upwards on {own - ALLOWED[package]}'
    used = {n for n in _imports(package) if n.startswith('hylos_') and n != package}
    assert used <= ALLOWED[package]


def test_the_graph_has_no_cycle():
    graph = {p: {d for d in _declared(p) if d.startswith('hylos_')} for p in PACKAGES}
    done, active = set(), []

    def visit(node):
        assert node not in active, f'cycle: {" -> ".join([*active, node])}'
        if node in done:
            return
        active.append(node)
        for dep in graph.get(node, ()):
            visit(dep)
        active.pop()
        done.add(node)

    for package in PACKAGES:
        visit(package)


def test_the_model_imports_no_ros():
    model = SRC / 'hylos_posture' / 'hylos_posture' / 'model'
    for path in model.glob('*.py'):
        tree = ast.parse(path.read_text(encoding='utf-8'))
        names = {alias.name.split('.')[0] for node in ast.walk(tree)
                 if isinstance(node, ast.Import) for alias in node.names}
        names |= {node.module.split('.')[0] for node in ast.walk(tree)
                  if isinstance(node, ast.ImportFrom) and node.level == 0}
        assert not names & {'rclpy', 'hylos_common', 'hylos_sim_bridge', 'hylos_bringup'}, \
            path.name
