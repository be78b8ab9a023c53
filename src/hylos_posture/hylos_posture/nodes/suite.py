"""The four control nodes in one process and one executor (docs/design.md, Pipeline and
time): the same classes as the separate executables, no code change, one hop of DDS less
per message.

``--without NODE`` (repeatable) leaves a node out: teleop drives without the trajectory
controller, whose zero cmd_vel while it has no path would compete with the joystick's
(docs/teleop.md).
"""

import argparse
import os
import sys

from hylos_common.cli import print_usage, wants_help
from hylos_common.node import run_nodes

from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolver
from hylos_posture.nodes.posture_controller import PostureController
from hylos_posture.nodes.state_estimator import StateEstimator
from hylos_posture.nodes.trajectory_controller import TrajectoryController

NODES = {'state_estimator': StateEstimator, 'posture_controller': PostureController,
         'trajectory_controller': TrajectoryController,
         'inverse_velocity_solver': InverseVelocitySolver}
USAGE = '[--without NODE ...]'


def selected_nodes(argv: list[str]) -> tuple:
    """The node classes to run: NODES less every ``--without`` before ``--ros-args``;
    SystemExit (code 2, with the reason) for a name that is not one of them."""
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    parser = argparse.ArgumentParser(prog='suite', add_help=False)
    parser.add_argument('--without', action='append', default=[], choices=sorted(NODES))
    left_out = set(parser.parse_known_args(own)[0].without)
    if left_out == set(NODES):
        parser.error('--without leaves no node to run')
    return tuple(cls for name, cls in NODES.items() if name not in left_out)


def main(args=None) -> int:
    argv = sys.argv if args is None else list(args)
    if wants_help(argv[1:]):
        print_usage(__doc__, USAGE, prog=os.path.basename(argv[0]))
        print(f'\nNODE: one of {", ".join(NODES)}.')
        return 0
    return run_nodes(selected_nodes(argv[1:]), args=argv, description=__doc__)


if __name__ == '__main__':
    sys.exit(main())
