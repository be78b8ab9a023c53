"""``publish_path``: publish a scenario's planned path on ``reference_path``.

Used by sim.launch.py, where no runner is present. The poses carry absolute stamps (the
scenario's timing in sim time), so the path is republished once a second for late
subscribers and the trajectory controller ignores the repeats.
"""

import sys

import rclpy
from hylos_common.cli import ROS_USAGE, print_usage, wants_help
from hylos_common.messages import QOS
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException

from hylos_bringup.reference_path import path_message
from hylos_bringup.scenario import load_scenario


def main(args=None):
    if wants_help(None if args is None else args[1:]):
        print_usage(__doc__, '<scenario name or YAML file>', prog='publish_path')
        return 0
    argv = rclpy.utilities.remove_ros_args(sys.argv if args is None else args)[1:]
    if len(argv) != 1:
        print(f'usage: publish_path <scenario name or YAML file> {ROS_USAGE}', file=sys.stderr)
        return 2
    try:
        message = path_message(load_scenario(argv[0]))
    except ValueError as error:
        print(f'publish_path: error: {error}', file=sys.stderr)
        return 1
    rclpy.init(args=args)
    node = rclpy.create_node('publish_path')
    publisher = node.create_publisher(Path, 'reference_path', QOS)
    # Wall-clock period: the bridge's clock may not run until the suite is complete.
    node.create_timer(1.0, lambda: publisher.publish(message),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
