"""The geometry of a calibration session in 3D: camera frustums and board poses, 3D sensor frame.

What the wizard's 3D view draws, so that a gap in the pose set is visible: where the boards
were held relative to the 3D sensor and, once the session is computed, the RGB and thermal
cameras. Qt-free; metres, the ``"sensor"`` frame (the 3D sensor's optical frame: x right, y
down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.geometry import CameraModel, Transform, undistort_pixels

F64 = NDArray[np.float64]


def frustum_segments(camera: CameraModel, T_ref_cam: Transform, depth_m: float) -> F64:  # noqa: N803
    """(8, 2, 3) line segments of a camera's view pyramid out to ``depth_m``, in the ``ref`` frame.

    The pyramid's apex is the optical centre; its base the rays through the four image corners
    (pixel centres at integers: the corners at -0.5 and size - 0.5), undistorted, cut at
    ``z = depth_m`` in the camera frame. Segments: apex to each base corner, then the base's four
    edges (corners in the order top left, top right, bottom right, bottom left of the image).
    """
    if not (np.isfinite(depth_m) and depth_m > 0):
        raise ValueError(f"frustum depth must be a positive length in metres, got {depth_m!r}")
    w, h = camera.width, camera.height
    corners_px = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    rays = undistort_pixels(corners_px, camera.K, camera.dist_array)  # (4, 2) x/z, y/z
    base_cam = np.c_[rays * depth_m, np.full(4, depth_m)]
    apex = T_ref_cam.apply(np.zeros((1, 3)))[0]
    base = T_ref_cam.apply(base_cam)
    seg = np.empty((8, 2, 3))
    seg[:4, 0] = apex
    seg[:4, 1] = base
    seg[4:, 0] = base
    seg[4:, 1] = np.roll(base, -1, axis=0)
    return seg


def board_outline(board: ChessboardModel, T_ref_board: Transform) -> F64:  # noqa: N803
    """(4, 3) outer corners of the board's frame in the ``ref`` frame, metres."""
    return T_ref_board.apply(board.outline_m())


@dataclass
class PoseScene:
    """Frustums and board outlines of a calibration session, 3D sensor frame, metres.

    Attributes
    ----------
    frustums:
        Camera name (``"sensor"``, ``"rgb"``, ``"thermal"``) -> (8, 2, 3) segments
        (:func:`frustum_segments`); the cameras whose pose is known.
    boards:
        View id -> (4, 3) board outline (:func:`board_outline`), the views whose board the 3D
        sensor measured.
    """

    frustums: dict[str, F64] = field(default_factory=dict)
    boards: dict[str, F64] = field(default_factory=dict)

    @property
    def points(self) -> F64:
        """(K, 3) every vertex (for framing a view)."""
        parts = [f.reshape(-1, 3) for f in self.frustums.values()] + list(self.boards.values())
        return np.vstack(parts) if parts else np.zeros((0, 3))


def pose_scene(
    board: ChessboardModel,
    sensor_camera: CameraModel,
    T_sensor_board: dict[str, Transform],  # noqa: N803
    cameras: dict[str, tuple[CameraModel, Transform]] | None = None,
    depth_m: float | None = None,
) -> PoseScene:
    """The :class:`PoseScene` of boards seen at ``T_sensor_board`` (view id -> pose).

    ``cameras``: name -> (model, ``T_sensor_<name>``) of the cameras whose pose is known (the
    RGB and thermal cameras once the session is computed). ``depth_m``: how far the frustums
    reach; default the boards' median distance from the sensor (0.8 m without boards).
    """
    boards = {vid: board_outline(board, T) for vid, T in T_sensor_board.items()}
    if depth_m is None:
        dist = [float(np.linalg.norm(T.apply(board.center_m[None])[0])) for T in T_sensor_board.values()]
        depth_m = float(np.median(dist)) if dist else 0.8
    scene = PoseScene(boards=boards)
    scene.frustums["sensor"] = frustum_segments(sensor_camera, Transform.identity("sensor", "sensor"), depth_m)
    for name, (model, T) in (cameras or {}).items():
        scene.frustums[name] = frustum_segments(model, T, depth_m)
    return scene
