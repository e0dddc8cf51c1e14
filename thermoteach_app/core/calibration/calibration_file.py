"""The calibration file: OpenCV FileStorage YAML, camera entries named like ROS camera_info.

Layout (every part optional except the date)::

    calibration_date: "2026-12-12T14:00:00Z"
    board: {cols, rows, square_size, copper_parity, border}
    camera_names: "rgb thermal sensor"
    rgb: {camera_name, image_width, image_height, camera_matrix, distortion_model: plumb_bob,
          distortion_coefficients, rms_px, rms_mm}
    transforms: {T_sensor_rgb: 4x4, T_sensor_thermal: 4x4, T_base_sensor: 4x4}
    quality: {<name>: value, ...}  e.g. rms_px_sensor_rgb, robot_rms_mm

Lengths in metres (transforms, square size), errors in px or mm as their names say.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from thermoteach_app.core.calibration.board import BoardError, ChessboardModel
from thermoteach_app.core.frames import BASE, RGB, SENSOR, THERMAL, Rig
from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.errors import InputFileError

_TRANSFORM_FRAMES = {
    "T_sensor_rgb": (RGB, SENSOR),
    "T_sensor_thermal": (THERMAL, SENSOR),
    "T_base_sensor": (SENSOR, BASE),
}


@dataclass
class CalibrationRecord:
    """Everything a calibration file holds.

    Attributes
    ----------
    cameras:
        Frame name -> camera model (``"rgb"``, ``"thermal"``, ``"sensor"`` or any name).
    camera_rms_px, camera_rms_mm:
        Frame name -> RMS reprojection error in pixels and in mm at the working distance.
    transforms:
        ``T_dst_src`` name -> transform (``T_sensor_rgb``, ``T_sensor_thermal``, ``T_base_sensor``
        or ``T_<a>_<b>`` for a stereo pair).
    quality:
        Other figures (pair RMS in px, extrinsic consistency in mm and degrees, robot residual mm).
    board:
        The board used.
    date:
        ISO 8601 UTC time of the calibration.
    """

    cameras: dict[str, CameraModel] = field(default_factory=dict)
    camera_rms_px: dict[str, float] = field(default_factory=dict)
    camera_rms_mm: dict[str, float] = field(default_factory=dict)
    transforms: dict[str, Transform] = field(default_factory=dict)
    quality: dict[str, float] = field(default_factory=dict)
    board: ChessboardModel | None = None
    date: str = field(default_factory=lambda: datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"))


def write_calibration(path: str | Path, rec: CalibrationRecord) -> Path:
    """Write ``rec`` as OpenCV FileStorage YAML to ``path``; returns the path."""
    import cv2

    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise InputFileError(path, "calibration output must end in .yaml or .yml")
    path.parent.mkdir(parents=True, exist_ok=True)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise InputFileError(path, "cannot open for writing")
    try:
        fs.write("calibration_date", rec.date)
        if rec.board is not None:
            fs.startWriteStruct("board", cv2.FileNode_MAP)
            fs.write("cols", rec.board.cols)
            fs.write("rows", rec.board.rows)
            fs.write("square_size", rec.board.square_m)
            fs.write("copper_parity", rec.board.copper_parity)
            fs.write("border", rec.board.border_m)
            fs.endWriteStruct()
        if rec.cameras:
            fs.write("camera_names", " ".join(rec.cameras))
        for name, cam in rec.cameras.items():
            fs.startWriteStruct(name, cv2.FileNode_MAP)
            fs.write("camera_name", name)
            fs.write("image_width", cam.width)
            fs.write("image_height", cam.height)
            fs.write("camera_matrix", cam.K)
            fs.write("distortion_model", "plumb_bob")
            fs.write("distortion_coefficients", cam.dist_array[:5].reshape(1, 5))
            if name in rec.camera_rms_px:
                fs.write("rms_px", float(rec.camera_rms_px[name]))
            if name in rec.camera_rms_mm:
                fs.write("rms_mm", float(rec.camera_rms_mm[name]))
            fs.endWriteStruct()
        if rec.transforms:
            fs.startWriteStruct("transforms", cv2.FileNode_MAP)
            for tname, t in rec.transforms.items():
                fs.write(tname, np.asarray(t.matrix))
            fs.endWriteStruct()
        if rec.quality:
            fs.startWriteStruct("quality", cv2.FileNode_MAP)
            for qname, q in rec.quality.items():
                fs.write(qname, float(q))
            fs.endWriteStruct()
    finally:
        fs.release()
    return path


def _frames_of(tname: str) -> tuple[str, str]:
    if tname in _TRANSFORM_FRAMES:
        return _TRANSFORM_FRAMES[tname]
    parts = tname.split("_")
    if len(parts) != 3 or parts[0] != "T":
        raise ValueError(f"transform name {tname!r} is not T_<dst>_<src>")
    return parts[2], parts[1]


def read_calibration(path: str | Path) -> CalibrationRecord:
    """Read a calibration YAML written by :func:`write_calibration` (or by hand in that layout)."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, "calibration file not found")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise InputFileError(path, f"not an OpenCV YAML file ({exc.msg.strip()})") from exc
    if not fs.isOpened():
        raise InputFileError(path, "not an OpenCV YAML file")
    rec = CalibrationRecord()
    try:
        date = fs.getNode("calibration_date")
        if date.empty():
            raise InputFileError(path, "field calibration_date is missing")
        rec.date = date.string()
        b = fs.getNode("board")
        if not b.empty():
            try:
                rec.board = ChessboardModel(
                    int(b.getNode("cols").real()),
                    int(b.getNode("rows").real()),
                    float(b.getNode("square_size").real()),
                    int(b.getNode("copper_parity").real()),
                    float(b.getNode("border").real()),
                )
            except BoardError as exc:
                raise InputFileError(path, f"field board: {exc}") from exc
        names = fs.getNode("camera_names")
        for name in names.string().split() if not names.empty() else []:
            n = fs.getNode(name)
            if n.empty():
                raise InputFileError(path, f"camera {name!r} is listed but has no entry")
            k = n.getNode("camera_matrix").mat()
            d = n.getNode("distortion_coefficients").mat()
            if k is None or k.shape != (3, 3):
                raise InputFileError(path, f"field {name}.camera_matrix must be a 3x3 matrix")
            if d is None or d.size not in (4, 5, 8):
                raise InputFileError(path, f"field {name}.distortion_coefficients must have 4, 5 or 8 values")
            w, h = int(n.getNode("image_width").real()), int(n.getNode("image_height").real())
            try:
                cam = CameraModel(w, h, k[0, 0], k[1, 1], k[0, 2], k[1, 2], tuple(d.ravel()), name)
            except ValueError as exc:
                raise InputFileError(path, f"field {name}: {exc}") from exc
            rec.cameras[name] = cam
            for key, target in (("rms_px", rec.camera_rms_px), ("rms_mm", rec.camera_rms_mm)):
                if not n.getNode(key).empty():
                    target[name] = float(n.getNode(key).real())
        tnode = fs.getNode("transforms")
        if not tnode.empty():
            for tname in tnode.keys():
                m = tnode.getNode(tname).mat()
                try:
                    src, dst = _frames_of(tname)
                    rec.transforms[tname] = Transform(np.asarray(m, float), src, dst)
                except (ValueError, TypeError) as exc:
                    raise InputFileError(path, f"field transforms.{tname}: {exc}") from exc
        qnode = fs.getNode("quality")
        if not qnode.empty():
            rec.quality = {q: float(qnode.getNode(q).real()) for q in qnode.keys()}
    finally:
        fs.release()
    return rec


def load_rig(path: str | Path) -> Rig:
    """The :class:`Rig` of a full rig calibration file (three cameras and three transforms)."""
    rec = read_calibration(path)
    path = Path(path)
    for name in (SENSOR, RGB, THERMAL):
        if name not in rec.cameras:
            raise InputFileError(path, f"camera {name!r} is missing: not a full rig calibration")
    for tname in _TRANSFORM_FRAMES:
        if tname not in rec.transforms:
            hint = " (run the robot registration)" if tname == "T_base_sensor" else ""
            raise InputFileError(path, f"transform {tname} is missing{hint}")
    return Rig(
        depth_camera=rec.cameras[SENSOR],
        rgb_camera=rec.cameras[RGB],
        thermal_camera=rec.cameras[THERMAL],
        T_sensor_rgb=rec.transforms["T_sensor_rgb"],
        T_sensor_thermal=rec.transforms["T_sensor_thermal"],
        T_base_sensor=rec.transforms["T_base_sensor"],
    )
