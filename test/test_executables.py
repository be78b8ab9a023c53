"""Every console script of every package: ``--help`` prints usage and exits 0 at once,
without initialising rclpy (no ROS log file) or starting a simulator (issue 11 item 8)."""

import ast
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def console_scripts() -> list[tuple[str, str]]:
    """(package, executable) of every ``console_scripts`` entry of src/*/setup.py."""
    found = []
    for setup in sorted(ROOT.glob('src/*/setup.py')):
        tree = ast.parse(setup.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Dict):
                for key, value in zip(node.keys, node.values, strict=True):
                    if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                        found += [(setup.parent.name, ast.literal_eval(e).split('=')[0].strip())
                                  for e in value.elts]
    return found


SCRIPTS = console_scripts()


def test_every_package_has_its_scripts_listed():
    names = {name for _, name in SCRIPTS}
    assert {'sim_bridge', 'state_estimator', 'posture_controller', 'trajectory_controller',
            'inverse_velocity_solver', 'suite', 'publish_path', 'run_scenario'} <= names


@pytest.mark.parametrize(('package', 'name'), SCRIPTS, ids=[n for _, n in SCRIPTS])
def test_help_prints_usage_and_starts_nothing(package, name, tmp_path):
    log_dir = tmp_path / 'ros_log'
    env = {**os.environ, 'ROS_LOG_DIR': str(log_dir), 'ROS_AUTOMATIC_DISCOVERY_RANGE':
           'LOCALHOST', 'ROS_DOMAIN_ID': '17'}
    result = subprocess.run([str(ROOT / 'install' / package / 'lib' / package / name), '--help'],
                            capture_output=True, text=True, timeout=30, env=env,
                            stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr
    assert f'usage: {name}' in result.stdout, result.stdout
    assert 'unknown scenario' not in result.stdout + result.stderr
    assert not log_dir.exists() or not any(log_dir.rglob('*.log')), 'rclpy was initialised'
