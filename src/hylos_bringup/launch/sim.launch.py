"""The simulated Hylos and the whole posture suite: ``ros2 launch hylos_bringup sim.launch.py``.

Starts ``sim_bridge`` (PyBullet, lock-step) and the four control nodes, each with
nodes.yaml and the scenario's overrides (the parameters ``run_scenario`` gives them), plus
``publish_path`` for the scenario's planned path. Arguments: ``scenario`` (a name in
config/scenarios or a YAML file), ``gui``, ``namespace``, ``use_sim_time``.
For recorded, judged runs use ``run_scenario`` instead.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable) of every node started, each with the executable as node name.
NODES = (('hylos_sim_bridge', 'sim_bridge'), ('hylos_posture', 'state_estimator'),
         ('hylos_posture', 'posture_controller'), ('hylos_posture', 'trajectory_controller'),
         ('hylos_posture', 'inverse_velocity_solver'))


def _nodes(context):
    from hylos_bringup.scenario import load_scenario, node_parameters

    params_file = os.path.join(get_package_share_directory('hylos_bringup'), 'config',
                               'nodes.yaml')
    scenario_arg = LaunchConfiguration('scenario').perform(context)
    scenario = load_scenario(scenario_arg).with_overrides(
        gui=LaunchConfiguration('gui').perform(context).lower() == 'true')
    namespace = LaunchConfiguration('namespace').perform(context)
    use_sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() == 'true'
    overrides = node_parameters(scenario)
    actions = []
    for package, name in NODES:
        parameters = dict(overrides[name], use_sim_time=use_sim_time)
        actions.append(Node(package=package, executable=name, name=name, namespace=namespace,
                            parameters=[params_file, parameters], output='screen'))
    actions.append(Node(package='hylos_bringup', executable='publish_path', name='publish_path',
                        namespace=namespace, output='screen',
                        arguments=[scenario_arg],
                        parameters=[{'use_sim_time': use_sim_time}]))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='asymmetric',
                              description='scenario name (config/scenarios) or YAML file'),
        DeclareLaunchArgument('gui', default_value='false',
                              description='open the PyBullet window'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and topic'),
        DeclareLaunchArgument('use_sim_time', default_value='true',
                              description='nodes follow the bridge clock'),
        OpaqueFunction(function=_nodes),
    ])
