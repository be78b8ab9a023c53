"""The launch files, checked without ``ros2 launch`` (not installable here): they parse,
every package and executable they start exists and is installed, every parameter file
they name exists, and the nodes they start are the ones the runner starts."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'src' / 'hylos_bringup' / 'launch'
CONTROL_NODES = {'state_estimator', 'posture_controller', 'trajectory_controller',
                 'inverse_velocity_solver'}


def _tree(name):
    return ast.parse((LAUNCH / name).read_text(), filename=name)


def _string_constants(tree):
    return {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str)}


def _started(tree):
    """(package, executable) pairs the file starts: the literal NODES table that its
    Node(package=..., executable=...) calls iterate over, plus literal Node calls."""
    pairs = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', '') == 'NODES'
                                                for t in node.targets):
            pairs |= set(ast.literal_eval(node.value))
        if isinstance(node, ast.Call) and getattr(node.func, 'id', '') == 'Node':
            kwargs = {k.arg: k.value for k in node.keywords}
            assert {'package', 'executable', 'name'} <= set(kwargs)
            if isinstance(kwargs['package'], ast.Constant):
                pairs.add((kwargs['package'].value, kwargs['executable'].value))
    return pairs


def _entry_points(package):
    tree = ast.parse((ROOT / 'src' / package / 'setup.py').read_text())
    return {n.value.split('=')[0].strip() for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and ' = ' in n.value}


@pytest.mark.parametrize('name', ['sim.launch.py', 'robot.launch.py'])
def test_launch_file_parses_and_declares_generate_launch_description(name):
    tree = _tree(name)
    functions = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in functions


@pytest.mark.parametrize('name, expected', [
    ('sim.launch.py', CONTROL_NODES | {'sim_bridge', 'publish_path'}),
    ('robot.launch.py', CONTROL_NODES),
])
def test_every_executable_exists_and_is_installed(name, expected):
    started = _started(_tree(name))
    for package, exe in started:
        assert exe in _entry_points(package), f'{package} declares no {exe}'
        assert (ROOT / 'install' / package / 'lib' / package / exe).exists(), \
            f'{package}/{exe} is not installed'
    assert {exe for _, exe in started} == expected


@pytest.mark.parametrize('name', ['sim.launch.py', 'robot.launch.py'])
def test_parameter_files_and_arguments(name):
    tree = _tree(name)
    strings = _string_constants(tree)
    yaml_files = {s for s in strings if s.endswith('.yaml')}
    assert yaml_files == {'nodes.yaml'}
    for f in yaml_files:
        assert (ROOT / 'src' / 'hylos_bringup' / 'config' / f).is_file()
        assert (ROOT / 'install' / 'hylos_bringup' / 'share' / 'hylos_bringup' / 'config'
                / f).exists()
    declared = {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', '') == 'DeclareLaunchArgument'}
    wanted = ({'scenario', 'gui', 'namespace', 'use_sim_time', 'teleop'} if name == 'sim.launch.py'
              else {'namespace', 'use_sim_time', 'posture_mode', 'trajectory_mode',
                    'params_file'})
    assert declared == wanted
    used = {n.args[0].value for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, 'id', '') == 'LaunchConfiguration'}
    assert used == declared, 'every argument is used, every used one declared'


def test_launch_files_are_installed():
    share = ROOT / 'install' / 'hylos_bringup' / 'share' / 'hylos_bringup' / 'launch'
    for name in ('sim.launch.py', 'robot.launch.py'):
        assert (share / name).exists()


def test_sim_launch_starts_what_run_scenario_starts():
    from hylos_bringup.run_scenario import CONTROL_NODES as RUNNER_NODES
    started = _started(_tree('sim.launch.py'))
    assert {('hylos_posture', n) for n in RUNNER_NODES} | {('hylos_sim_bridge', 'sim_bridge')} \
        <= started


@pytest.mark.parametrize('name', ['sim.launch.py', 'robot.launch.py'])
def test_every_node_follows_the_namespaced_clock(name):
    """Under a namespace the bridge's clock is <ns>/clock: every Node remaps rclpy's
    absolute /clock to the relative clock (test_launch_namespace.py runs it)."""
    tree = _tree(name)
    remaps = [ast.literal_eval(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
              and any(getattr(t, 'id', '') == 'CLOCK_REMAP' for t in n.targets)]
    assert remaps == [[('/clock', 'clock')]]
    calls = [n for n in ast.walk(tree)
             if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'Node']
    assert calls
    for call in calls:
        kwargs = {k.arg: k.value for k in call.keywords}
        assert getattr(kwargs.get('remappings'), 'id', '') == 'CLOCK_REMAP'
