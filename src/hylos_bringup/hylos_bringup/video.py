"""A video of a run, rendered headless after it from the recorded series (``--video``).

A PyBullet DIRECT client of its own, with no physics, holds the terrain (a coarse visual
mesh in two tones of 0.5 m tiles, so that motion reads), the rover of the run's
``robot_description`` and the commanded path as dots on the ground. Each frame puts the
rover at its ground-truth pose and joint angles at that time and takes a TinyRenderer
image from a chase camera behind and to the left of the heading. Rendering from the
series, not inside the bridge, keeps the lock-step loop as fast as without video; the
coarse terrain mesh is what keeps a frame cheap (TinyRenderer's cost grows with the
triangles of a full-resolution heightfield).

Writes ``video.mp4`` (H.264, imageio-ffmpeg's own ffmpeg), ``video.gif`` (half size,
every other frame) and ``still.png`` (one frame).
"""

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FPS = 10.0
SIZE = (384, 288)              # pixels; multiples of 16 for H.264's macro blocks
GIF_SCALE, GIF_EVERY = 2, 2    # the GIF: half size, every other frame
RENDER_TRIANGLES = 3000        # of the terrain mesh (the full grid is ~25 000)
TILE = 0.5                     # m, side of the two-tone ground tiles
PATH_DOT_SPACING = 0.04        # m between the dots of the commanded path
CAMERA_OFFSET = (-1.1, 0.75, 0.55)   # m, from the platform, in its heading frame
HEADING_TIME_CONSTANT = 1.0    # s, low-pass of the camera heading (no shake on a roll)


@dataclass(frozen=True)
class VideoFiles:
    mp4: Path
    gif: Path
    still: Path
    frames: int
    size: tuple[int, int]


def frame_times(t: np.ndarray, fps: float = FPS) -> np.ndarray:
    """Times of the frames: every 1/fps s from the first sample to the last."""
    count = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    return t[0] + np.arange(count) / fps


class Scene:
    """The render world: terrain, path dots and the rover, moved by :meth:`pose`."""

    def __init__(self, urdf: str, triangles: np.ndarray, path_xyz: np.ndarray):
        import pybullet
        from pybullet_utils.bullet_client import BulletClient
        self.pybullet = pybullet
        self.client = c = BulletClient(pybullet.DIRECT)
        self._add_ground(triangles)
        if len(path_xyz):
            dot = c.createVisualShape(pybullet.GEOM_CYLINDER, radius=0.012, length=0.004,
                                      rgbaColor=[0.85, 0.1, 0.1, 1.0])
            for start in range(0, len(path_xyz), 100):   # batches: PyBullet's limit
                c.createMultiBody(0.0, -1, dot,
                                  batchPositions=path_xyz[start:start + 100].tolist())
        handle, path = tempfile.mkstemp(suffix='.urdf', prefix='hylos_video_')
        try:
            with os.fdopen(handle, 'w', encoding='utf-8') as stream:
                stream.write(urdf)
            self.robot = c.loadURDF(path, [0.0, 0.0, 0.0])
        finally:
            os.unlink(path)
        self.joints = {c.getJointInfo(self.robot, j)[1].decode(): j
                       for j in range(c.getNumJoints(self.robot))}

    def _add_ground(self, triangles: np.ndarray) -> None:
        c, pybullet = self.client, self.pybullet
        # Tiles of whole mesh cells (both triangles of a cell share a tile): clean edges.
        low = triangles.min(axis=1)
        cell = np.ptp(triangles[..., :2], axis=1).min(axis=0)
        side = np.maximum(np.round(TILE / cell), 1.0) * cell
        index = np.floor((low[:, :2] - low[:, :2].min(axis=0)) / side + 1e-6)
        tile = index.sum(axis=1) % 2
        normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        for parity, colour in ((0, [0.78, 0.74, 0.62, 1.0]), (1, [0.62, 0.58, 0.48, 1.0])):
            part = triangles[tile == parity]
            if not len(part):
                continue
            vertices = part.reshape(-1, 3)
            shape = c.createVisualShape(
                pybullet.GEOM_MESH, vertices=vertices.tolist(),
                indices=list(range(len(vertices))), rgbaColor=colour,
                normals=np.repeat(normals[tile == parity], 3, axis=0).tolist())
            c.createMultiBody(0.0, -1, shape)

    def pose(self, position, quaternion, joints: dict[str, float]) -> None:
        c = self.client
        c.resetBasePositionAndOrientation(self.robot, list(position), list(quaternion))
        for name, value in joints.items():
            if name in self.joints:
                c.resetJointState(self.robot, self.joints[name], float(value))

    def render(self, eye, target, size=SIZE) -> np.ndarray:
        c, pybullet = self.client, self.pybullet
        width, height = size
        view = c.computeViewMatrix(list(eye), list(target), [0.0, 0.0, 1.0])
        projection = c.computeProjectionMatrixFOV(55.0, width / height, 0.05, 30.0)
        image = c.getCameraImage(width, height, view, projection,
                                 renderer=pybullet.ER_TINY_RENDERER,
                                 flags=pybullet.ER_NO_SEGMENTATION_MASK)
        return np.reshape(np.asarray(image[2], dtype=np.uint8), (height, width, 4))[..., :3]

    def close(self) -> None:
        self.client.disconnect()


def _path_dots(terrain, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points every PATH_DOT_SPACING along the polyline (x, y), on the ground."""
    steps = np.hypot(np.diff(x), np.diff(y))
    arc = np.concatenate(([0.0], np.cumsum(steps)))
    if arc[-1] <= 0.0:
        return np.zeros((0, 3))
    s = np.arange(0.0, arc[-1], PATH_DOT_SPACING)
    px, py = np.interp(s, arc, x), np.interp(s, arc, y)
    return np.column_stack((px, py, terrain.height(px, py) + 0.003))


def _sample(t: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The last sample at or before each time (the rover as recorded, not interpolated)."""
    k = np.clip(np.searchsorted(t, at + 1e-9, side='right') - 1, 0, len(t) - 1)
    return values[k]


def render_video(columns: dict, urdf: str, terrain, path_xy: tuple[np.ndarray, np.ndarray],
                 folder: Path, still_time: float | None = None, fps: float = FPS,
                 size: tuple[int, int] = SIZE) -> VideoFiles:
    """Render the run of ``columns`` (analysis.read_run) into ``folder``."""
    import imageio.v2 as imageio
    from hylos_description.geometry import JOINT_KINDS, LEGS
    from hylos_description.rotations import quaternion_from_rpy
    from hylos_sim_bridge.terrain_mesh import terrain_triangles

    t = np.asarray(columns['t'], dtype=float)
    times = frame_times(t, fps)
    pose = np.column_stack([columns[f'gt_{k}'] for k in ('x', 'y', 'z', 'roll', 'pitch', 'yaw')])
    pairs = [(kind, leg) for kind in JOINT_KINDS for leg in LEGS]
    names = [f'{leg}_{kind}' for kind, leg in pairs]   # the series are kind_leg
    joints = np.column_stack([columns[f'{kind}_{leg}'] for kind, leg in pairs])
    poses, joint_frames = _sample(t, pose, times), _sample(t, joints, times)
    centre = (float(pose[0, 0]), float(pose[0, 1]))
    scene = Scene(urdf, terrain_triangles(terrain, centre, RENDER_TRIANGLES),
                  _path_dots(terrain, *path_xy))
    still_time = times[len(times) // 2] if still_time is None else still_time
    still_index = int(np.argmin(np.abs(times - still_time)))
    folder = Path(folder)
    files = VideoFiles(folder / 'video.mp4', folder / 'video.gif', folder / 'still.png',
                       len(times), size)
    gif_frames = []
    heading = float(poses[0, 5])
    blend = (1.0 / fps) / (HEADING_TIME_CONSTANT + 1.0 / fps)
    try:
        with imageio.get_writer(files.mp4, fps=fps, codec='libx264', quality=7,
                                pixelformat='yuv420p', macro_block_size=16) as writer:
            for k, (x, y, z, roll, pitch, yaw) in enumerate(poses):
                heading += blend * math.remainder(yaw - heading, 2.0 * math.pi)
                scene.pose((x, y, z), quaternion_from_rpy(roll, pitch, yaw),
                           dict(zip(names, joint_frames[k], strict=True)))
                c, s = math.cos(heading), math.sin(heading)
                dx, dy, dz = CAMERA_OFFSET
                eye = (x + c * dx - s * dy, y + s * dx + c * dy, z + dz)
                frame = scene.render(eye, (x + 0.2 * c, y + 0.2 * s, z - 0.1), size)
                writer.append_data(frame)
                if k % GIF_EVERY == 0:
                    gif_frames.append(frame[::GIF_SCALE, ::GIF_SCALE])
                if k == still_index:
                    imageio.imwrite(files.still, frame)
    finally:
        scene.close()
    imageio.mimsave(files.gif, gif_frames, duration=1000.0 * GIF_EVERY / fps, loop=0)
    return files
