"""The posture suite for a real Hylos: ``ros2 launch hylos_bringup robot.launch.py``.

Starts the four control nodes only, each with its section of nodes.yaml; the robot's
driver serves the hardware topics of docs/design.md, "Topic contract" (joint_states, imu,
contact_forces/*, joint_commands); robot_state_publisher, where installed, turns
robot_description and joint_states into the link tree on /tf. Arguments: ``namespace``,
``use_sim_time`` (false on hardware), ``posture_mode`` (nominal, slope, stability, commanded, off),
``trajectory_mode`` (open_loop, closed_loop), ``params_file`` (defaults to the installed
nodes.yaml). With ``use_sim_time`` under a namespace, the clock is ``<namespace>/clock``
like every other topic, so each node has rclpy's absolute ``/clock`` remapped to the
relative ``clock``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable) of every node started, each with the executable as node name.
NODES = (('hylos_posture', 'state_estimator'), ('hylos_posture', 'posture_controller'),
         ('hylos_posture', 'trajectory_controller'),
         ('hylos_posture', 'inverse_velocity_solver'))
# rclpy's time source listens to the absolute /clock; a namespaced clock is <ns>/clock.
CLOCK_REMAP = [('/clock', 'clock')]


def _nodes(context):
    from hylos_bringup.config import config_path, node_section, robot_state_publisher

    params_file = LaunchConfiguration('params_file').perform(context) or config_path(
        'nodes.yaml')
    namespace = LaunchConfiguration('namespace').perform(context)
    use_sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() == 'true'
    modes = {
        'posture_controller': {'mode': LaunchConfiguration('posture_mode').perform(context)},
        'trajectory_controller': {
            'mode': LaunchConfiguration('trajectory_mode').perform(context)},
    }
    return [Node(package=package, executable=name, name=name, namespace=namespace,
                 parameters=[node_section(name, params_file),
                             {'use_sim_time': use_sim_time, **modes.get(name, {})}],
                 remappings=CLOCK_REMAP, output='screen')
            for package, name in NODES] + robot_state_publisher(namespace, use_sim_time,
                                                                CLOCK_REMAP)


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and topic'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow <namespace>/clock instead of the system '
                              'clock'),
        DeclareLaunchArgument('posture_mode', default_value='nominal',
                              description='nominal, slope, stability, commanded or off'),
        DeclareLaunchArgument('trajectory_mode', default_value='closed_loop',
                              description='open_loop (the paper) or closed_loop'),
        DeclareLaunchArgument('params_file', default_value='',
                              description='parameter file (default: the installed '
                              'nodes.yaml)'),
        OpaqueFunction(function=_nodes),
    ])
