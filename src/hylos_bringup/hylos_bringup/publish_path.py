"""``publish_path``: publish a scenario's planned path on ``reference_path``.

Used by sim.launch.py, where no runner is present. The poses carry absolute stamps (the
scenario's timing in sim time), so the path is republished once a second for late
subscribers and the trajectory controller ignores the repeats.
"""

import sys
from functools import partial

import rclpy
from hylos_common.cli import ROS_USAGE, print_usage, wants_help
from hylos_common.messages import QOS
from hylos_common.node import SuiteNode, run_nodes
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType

from hylos_bringup.reference_path import path_message
from hylos_bringup.scenario import load_scenario


class PathPublisher(SuiteNode):
    """Publishes ``message`` on ``reference_path`` once a second (wall clock: the bridge's
    clock may not run until the suite is complete)."""

    def __init__(self, message: Path, **kwargs):
        super().__init__('publish_path', **kwargs)
        publisher = self.create_publisher(Path, 'reference_path', QOS)
        self.create_timer(1.0, lambda: publisher.publish(message),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))


def main(args=None) -> int:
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
    return run_nodes([partial(PathPublisher, message)], args=args, description=__doc__)


if __name__ == '__main__':
    sys.exit(main())
