"""``--help`` of the executables: usage printed before rclpy, DDS or a simulator starts."""

import os
import sys

ROS_USAGE = ('[--ros-args [-p NAME:=VALUE] [-r FROM:=TO] [--params-file FILE] '
             '[--log-level LEVEL]]')


def wants_help(argv: list[str] | None = None) -> bool:
    """Whether ``-h`` or ``--help`` comes before ``--ros-args`` (after it, rclpy's own)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if '--ros-args' in argv:
        argv = argv[:argv.index('--ros-args')]
    return '-h' in argv or '--help' in argv


def print_usage(description: str | None, arguments: str = '', prog: str | None = None
                ) -> None:
    """Usage of ``prog`` (default: the running script), then the first paragraph of
    ``description`` (a module docstring)."""
    prog = prog or os.path.basename(sys.argv[0])
    print(f'usage: {prog} {arguments + " " if arguments else ""}{ROS_USAGE}')
    summary = (description or '').strip().split('\n\n')[0]
    if summary:
        print('\n' + summary)
    print('\nParameters: `ros2 param describe` on the running node, or the docs/ of the '
          'package; every node also takes the standard ROS arguments above.')
