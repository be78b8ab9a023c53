"""A scenario's reference trajectory as the ``reference_path`` message (docs/design.md,
"Topics"): poses in odom, pose stamps the absolute sim times of the trajectory."""

import math

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg

from hylos_bringup.scenario import Scenario, reference_trajectory


def path_message(scenario: Scenario):
    """The planned path as nav_msgs/Path in odom, pose stamps = absolute sim times."""
    reference = reference_trajectory(scenario)
    msg = PathMsg()
    msg.header.frame_id = 'odom'
    for t, x, y, yaw in zip(reference.t, reference.x, reference.y, reference.yaw, strict=True):
        pose = PoseStamped()
        pose.header.frame_id = 'odom'
        sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
        pose.header.stamp.sec, pose.header.stamp.nanosec = sec, nsec
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        msg.poses.append(pose)
    if msg.poses:
        msg.header.stamp = msg.poses[0].header.stamp
    return msg
