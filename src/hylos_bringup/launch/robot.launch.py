"""The posture suite for a real Hylos: ``ros2 launch hylos_bringup robot.launch.py``.

Starts the four control nodes only, with nodes.yaml; the robot's driver serves the
hardware topics of DESIGN.md section 4 (joint_states, imu, contact_forces/*,
joint_commands). Arguments: ``namespace``, ``use_sim_time`` (false on hardware),
``posture_mode`` (nominal, slope, commanded, off), ``trajectory_mode`` (open_loop,
closed_loop), ``params_file`` (defaults to the installed nodes.yaml).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

# (package, executable) of every node started, each with the executable as node name.
NODES = (('hylos_posture', 'state_estimator'), ('hylos_posture', 'posture_controller'),
         ('hylos_posture', 'trajectory_controller'),
         ('hylos_posture', 'inverse_velocity_solver'))


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('hylos_bringup'), 'config',
                                  'nodes.yaml')
    namespace = LaunchConfiguration('namespace')
    use_sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    modes = {
        'posture_controller': {'mode': LaunchConfiguration('posture_mode')},
        'trajectory_controller': {'mode': LaunchConfiguration('trajectory_mode')},
    }
    nodes = [Node(package=package, executable=name, name=name, namespace=namespace,
                  parameters=[LaunchConfiguration('params_file'),
                              {'use_sim_time': use_sim_time, **modes.get(name, {})}],
                  output='screen')
             for package, name in NODES]
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and topic'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock instead of the system clock'),
        DeclareLaunchArgument('posture_mode', default_value='nominal',
                              description='nominal, slope, commanded or off'),
        DeclareLaunchArgument('trajectory_mode', default_value='closed_loop',
                              description='open_loop (the paper) or closed_loop'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameter file (nodes.yaml)'),
        *nodes,
    ])
