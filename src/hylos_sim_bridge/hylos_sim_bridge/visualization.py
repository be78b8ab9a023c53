"""What the bridge gives viewers (RViz, Foxglove): the terrain as a latched
visualization_msgs/Marker and the link tree of the URDF on ``/tf`` (docs/visualization.md).
"""

import numpy as np
from geometry_msgs.msg import Point
from hylos_common.tf import TfWriter, set_transform
from hylos_description.link_tree import LinkTree
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker

from hylos_sim_bridge.terrain import Terrain
from hylos_sim_bridge.terrain_mesh import height_colours, terrain_triangles

WORLD_FRAME = 'world'


def terrain_marker(terrain: Terrain, centre=(0.0, 0.0), frame: str = WORLD_FRAME) -> Marker:
    """The ground as one TRIANGLE_LIST, coloured by height, in the terrain's frame."""
    vertices = terrain_triangles(terrain, centre).reshape(-1, 3)
    marker = Marker()
    marker.header.frame_id = frame
    marker.ns, marker.id = 'terrain', 0
    marker.type, marker.action = Marker.TRIANGLE_LIST, Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = 1.0
    marker.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
    marker.frame_locked = True
    marker.points = [Point(x=x, y=y, z=z) for x, y, z in vertices.tolist()]
    marker.colors = [ColorRGBA(r=r, g=g, b=b, a=a)
                     for r, g, b, a in height_colours(vertices).tolist()]
    return marker


class LinkTreeTf:
    """robot_state_publisher's output without it: the URDF's moving joints on /tf at each
    joint_states, its fixed joints once on /tf_static."""

    def __init__(self, urdf: str, joint_names):
        self.tree = LinkTree.from_urdf(urdf)
        self.joint_names = list(joint_names)
        self.writer = TfWriter((j.parent, j.child) for j in self.tree.moving
                               if j.name in self.joint_names)

    def message(self, positions: np.ndarray, stamp):
        """The /tf message of the joint values (in ``joint_names`` order) at ``stamp``."""
        values = dict(zip(self.joint_names, positions.tolist(), strict=True))
        for t in self.tree.transforms(values):
            set_transform(self.writer.transform(t.child), t.translation, t.rotation)
        return self.writer.stamped(stamp)

    def static_transforms(self):
        return self.tree.static_transforms()
