"""The four control nodes in one process and one executor (docs/design.md, Pipeline and
time): the same classes as the separate executables, no code change, one hop of DDS less
per message."""

import sys

from hylos_common.node import run_nodes

from hylos_posture.nodes.inverse_velocity_solver import InverseVelocitySolver
from hylos_posture.nodes.posture_controller import PostureController
from hylos_posture.nodes.state_estimator import StateEstimator
from hylos_posture.nodes.trajectory_controller import TrajectoryController

NODES = (StateEstimator, PostureController, TrajectoryController, InverseVelocitySolver)


def main(args=None) -> int:
    return run_nodes(NODES, args=args, description=__doc__)


if __name__ == '__main__':
    sys.exit(main())
