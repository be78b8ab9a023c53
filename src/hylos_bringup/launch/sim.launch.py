"""The simulated Hylos and the whole posture suite: ``ros2 launch hylos_bringup sim.launch.py``.

Starts ``sim_bridge`` (PyBullet, lock-step) and the four control nodes, each with its
section of nodes.yaml and the scenario's overrides (the parameters ``run_scenario`` gives
them), plus ``publish_path`` for the scenario's planned path, and robot_state_publisher
where it is installed (else the bridge publishes the link tree on /tf itself). Arguments:
``scenario`` (a name in config/scenarios or a YAML file), ``gui``, ``namespace``,
``use_sim_time``, and ``teleop``: true drives from a joystick or keyboard on
``cmd_vel`` (docs/teleop.md), so no trajectory controller and no path are started.
Under a namespace every topic moves with it, the bridge's ``clock`` included, so each node
has rclpy's absolute ``/clock`` remapped to the relative ``clock`` (docs/design.md,
"Topic contract"). For recorded, judged runs use ``run_scenario`` instead.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable) of every node started, each with the executable as node name.
NODES = (('hylos_sim_bridge', 'sim_bridge'), ('hylos_posture', 'state_estimator'),
         ('hylos_posture', 'posture_controller'), ('hylos_posture', 'trajectory_controller'),
         ('hylos_posture', 'inverse_velocity_solver'))
# rclpy's time source listens to the absolute /clock; the bridge publishes the relative
# clock, i.e. <namespace>/clock.
CLOCK_REMAP = [('/clock', 'clock')]


def _nodes(context):
    from hylos_bringup.scenario import load_scenario, node_parameters

    from hylos_bringup.config import config_path, node_section, robot_state_publisher

    params_file = config_path('nodes.yaml')
    scenario_arg = LaunchConfiguration('scenario').perform(context)
    scenario = load_scenario(scenario_arg).with_overrides(
        gui=LaunchConfiguration('gui').perform(context).lower() == 'true')
    namespace = LaunchConfiguration('namespace').perform(context)
    use_sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() == 'true'
    overrides = node_parameters(scenario)
    teleop = LaunchConfiguration('teleop').perform(context).lower() == 'true'
    actions = robot_state_publisher(namespace, use_sim_time, CLOCK_REMAP)
    for package, name in NODES:
        if teleop and name == 'trajectory_controller':
            continue
        parameters = dict(overrides[name], use_sim_time=use_sim_time)
        if name == 'sim_bridge':
            parameters['startup_observers'] = 0   # no recorder here to hold t_0 for
            # The link tree is robot_state_publisher's job where it is installed.
            parameters['publish_link_tf'] = not actions
        actions.append(Node(package=package, executable=name, name=name, namespace=namespace,
                            parameters=[node_section(name, params_file), parameters],
                            remappings=CLOCK_REMAP, output='screen'))
    if teleop:
        return actions
    actions.append(Node(package='hylos_bringup', executable='publish_path', name='publish_path',
                        namespace=namespace, output='screen',
                        arguments=[scenario_arg], remappings=CLOCK_REMAP,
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
        DeclareLaunchArgument('teleop', default_value='false',
                              description='drive on cmd_vel: no trajectory controller, no path'),
        OpaqueFunction(function=_nodes),
    ])
