"""The calibration session: every view, the detections and the results, saved as a folder.

Folder layout: ``session.json`` (board, the 3D sensor's camera model, the view list with robot
poses, touch points) and one ``<view_id>.npz`` per view (any of ``rgb`` (H, W, 3) uint8,
``thermal_c`` (H, W) float32 degrees C, ``intensity`` (H, W) uint8, ``depth_m`` (H, W) float32 m).
A view can be deleted and everything recomputed; results are never stored, only recomputed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.board3d import Board3D, detect_board_3d
from thermoteach_app.core.calibration.calibration_file import CalibrationRecord
from thermoteach_app.core.calibration.detect import Detection, DetectionConfig, detect_rgb, detect_thermal
from thermoteach_app.core.calibration.extrinsics import (
    ExtrinsicsResult,
    RefinedPair,
    calibrate_extrinsics,
    refine_pair,
    solve_board_pose,
)
from thermoteach_app.core.calibration.intrinsics import (
    CalibrationError,
    IntrinsicsConfig,
    IntrinsicsResult,
    calibrate_intrinsics,
)
from thermoteach_app.core.calibration.robot_registration import (
    RegistrationResult,
    register_hand_eye,
    register_touch_points,
)
from thermoteach_app.core.frames import RGB, SENSOR, THERMAL, Rig
from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.errors import InputFileError

FORMAT = "thermoteach-calibration-session"
_ARRAYS = ("rgb", "thermal_c", "intensity", "depth_m")


@dataclass
class CalibrationView:
    """One capture: any of the images, and the flange pose when the robot holds the board."""

    view_id: str
    rgb: NDArray[np.uint8] | None = None
    thermal_c: NDArray[np.float32] | None = None
    intensity: NDArray[np.uint8] | None = None
    depth_m: NDArray[np.float32] | None = None
    T_base_flange: Transform | None = None


@dataclass(frozen=True)
class TouchPointRecord:
    """The TCP at corner ``corner`` (board order) of view ``view_id``; ``p_base_m`` (3,) in the base frame."""

    view_id: str
    corner: int
    p_base_m: tuple[float, float, float]


@dataclass
class ViewDetections:
    """Detections of one view per modality (None where the view has no such image)."""

    rgb: Detection | None = None
    thermal: Detection | None = None
    board3d: Board3D | None = None


@dataclass
class SessionResult:
    """What a session computes.

    ``refined`` holds, per camera (``"rgb"``, ``"thermal"``), the joint refinement against the
    3D sensor; its intrinsics and pose are the final ones. ``failures`` maps view id ->
    modality -> reason for every view a detector rejected.
    """

    intrinsics: dict[str, IntrinsicsResult] = field(default_factory=dict)
    extrinsics: dict[str, ExtrinsicsResult] = field(default_factory=dict)
    refined: dict[str, RefinedPair] = field(default_factory=dict)
    robot: RegistrationResult | None = None
    rgb_thermal_rms_px: float = float("nan")
    failures: dict[str, dict[str, str]] = field(default_factory=dict)

    def camera(self, name: str) -> CameraModel:
        return self.refined[name].camera if name in self.refined else self.intrinsics[name].camera


class CalibrationSession:
    """Views of the copper-plastic board seen by the three sensors, and their calibration.

    Parameters
    ----------
    board:
        The board model.
    depth_camera:
        The 3D sensor's camera model (factory calibration; defines the ``"sensor"`` frame).
    """

    def __init__(
        self,
        board: ChessboardModel,
        depth_camera: CameraModel,
        detection: DetectionConfig | None = None,
        intrinsics: IntrinsicsConfig | None = None,
    ) -> None:
        self.board = board
        self.depth_camera = depth_camera
        self.detection = detection or DetectionConfig()
        self.intrinsics_cfg = intrinsics or IntrinsicsConfig(fix_k3=True)
        self.views: dict[str, CalibrationView] = {}
        self.touch_points: list[TouchPointRecord] = []
        self._detections: dict[str, ViewDetections] = {}

    def add_view(self, view: CalibrationView) -> str:
        if view.view_id in self.views:
            raise ValueError(f"view {view.view_id!r} already in the session")
        self.views[view.view_id] = view
        return view.view_id

    def copy(self) -> CalibrationSession:
        """A new session with the same views, touch points and cached detections (images shared, not copied)."""
        other = CalibrationSession(self.board, self.depth_camera, self.detection, self.intrinsics_cfg)
        other.views = dict(self.views)
        other.touch_points = list(self.touch_points)
        other._detections = dict(self._detections)
        return other

    def delete_view(self, view_id: str) -> None:
        """Remove a view (and its touch points); the next :meth:`compute` leaves it out."""
        if view_id not in self.views:
            raise KeyError(f"no view {view_id!r} in the session")
        del self.views[view_id]
        self._detections.pop(view_id, None)
        self.touch_points = [t for t in self.touch_points if t.view_id != view_id]

    def cache_detections(self, view_id: str, detections: ViewDetections) -> None:
        """Use detections made already (a live frame's) for view ``view_id`` instead of detecting again."""
        if view_id not in self.views:
            raise KeyError(f"no view {view_id!r} in the session")
        self._detections[view_id] = detections

    def cached_detections(self, view_id: str) -> ViewDetections | None:
        """Detections of view ``view_id`` made already (None: not detected yet; nothing is computed)."""
        return self._detections.get(view_id)

    def detections(self, view_id: str) -> ViewDetections:
        """Detections of one view (computed once, then cached)."""
        if view_id not in self._detections:
            v, b, cfg = self.views[view_id], self.board, self.detection
            det = ViewDetections()
            if v.rgb is not None:
                det.rgb = detect_rgb(v.rgb, b, cfg)
            if v.thermal_c is not None:
                det.thermal = detect_thermal(v.thermal_c, b, cfg)
            if v.intensity is not None and v.depth_m is not None:
                det.board3d = detect_board_3d(v.intensity, v.depth_m, self.depth_camera, b, cfg)
            self._detections[view_id] = det
        return self._detections[view_id]

    def _corners(
        self,
    ) -> tuple[dict[str, dict[str, NDArray]], dict[str, dict[str, str]], dict[str, tuple[int, int]]]:
        corners: dict[str, dict[str, NDArray]] = {RGB: {}, THERMAL: {}, SENSOR: {}}
        failures: dict[str, dict[str, str]] = {}
        sizes: dict[str, tuple[int, int]] = {}
        for vid in self.views:
            d = self.detections(vid)
            items = ((RGB, d.rgb), (THERMAL, d.thermal), (SENSOR, d.board3d.detection if d.board3d else None))
            for name, det in items:
                if det is None:
                    continue
                sizes[name] = det.image_size
                if det.found and (name != SENSOR or (d.board3d is not None and d.board3d.found)):
                    corners[name][vid] = det.corners
                else:
                    failures.setdefault(vid, {})[name] = det.reason
        return corners, failures, sizes

    def compute(self, fixed: dict[str, CameraModel] | None = None) -> SessionResult:
        """Detect, calibrate intrinsics, extrinsics (stereo, then joint refinement) and the robot base.

        Parameters
        ----------
        fixed:
            Camera name (``"rgb"``, ``"thermal"``) -> intrinsics loaded from an earlier
            calibration, used as they are: that camera's intrinsics are not calibrated (its
            views only place it relative to the 3D sensor; ``SessionResult.intrinsics`` has no
            entry for it). Its image size must be the views'.
        """
        corners, failures, sizes = self._corners()
        res = SessionResult(failures=failures)
        fixed = dict(fixed or {})
        for name in (RGB, THERMAL):
            if not corners[name]:
                continue
            cam = fixed.get(name)
            if cam is not None:
                if (cam.width, cam.height) != tuple(sizes[name]):
                    raise CalibrationError(
                        f"the loaded {name} intrinsics are for {cam.width}x{cam.height} images, the "
                        f"views are {sizes[name][0]}x{sizes[name][1]}"
                    )
                kept = dict(corners[name])
            else:
                intr = calibrate_intrinsics(corners[name], self.board, sizes[name], name, self.intrinsics_cfg)
                res.intrinsics[name] = intr
                cam = intr.camera
                kept = {v: c for v, c in corners[name].items() if v not in intr.rejected}
            ext = calibrate_extrinsics(corners[SENSOR], kept, self.board, self.depth_camera, cam)
            res.extrinsics[name] = ext
            res.refined[name] = refine_pair(
                corners[SENSOR],
                kept,
                self.board,
                self.depth_camera,
                cam,
                ext.T_ref_cam,
                self.intrinsics_cfg.fix_k3,
                {v: c for v, c in kept.items() if v not in corners[SENSOR]},
                fix_intrinsics=name in fixed,
            )
        if RGB in res.refined and THERMAL in res.refined:
            res.rgb_thermal_rms_px = self._rgb_thermal_rms(corners, res)
        res.robot = self._robot(corners)
        return res

    def _rgb_thermal_rms(self, corners: dict[str, dict[str, NDArray]], res: SessionResult) -> float:
        """Board pose from the RGB image, carried to the thermal camera through the rig, reprojected (px)."""
        cam_r, cam_t = res.camera(RGB), res.camera(THERMAL)
        t_thermal_rgb = res.refined[THERMAL].T_ref_cam.inverse() @ res.refined[RGB].T_ref_cam
        errs = []
        for vid in set(corners[RGB]) & set(corners[THERMAL]):
            pose = solve_board_pose(corners[RGB][vid], self.board, cam_r)
            uv, _ = cam_t.project((t_thermal_rgb @ pose).apply(self.board.object_points()))
            errs.append(np.sum((uv - corners[THERMAL][vid]) ** 2, axis=1))
        return float(np.sqrt(np.mean(np.concatenate(errs)))) if errs else float("nan")

    def _robot(self, corners: dict[str, dict[str, NDArray]]) -> RegistrationResult | None:
        if self.touch_points:
            ps, pb = [], []
            for t in self.touch_points:
                d = self.detections(t.view_id).board3d
                if d is None or not d.found:
                    raise CalibrationError(
                        f"touch point on view {t.view_id}: the 3D sensor did not see that board"
                    )
                assert d.corners_sensor is not None
                ps.append(d.corners_sensor[t.corner])
                pb.append(t.p_base_m)
            return register_touch_points(np.array(ps), np.array(pb))
        poses, flanges = [], []
        for vid, v in self.views.items():
            d = self.detections(vid).board3d
            if v.T_base_flange is not None and d is not None and d.T_sensor_board is not None:
                poses.append(d.T_sensor_board)
                flanges.append(v.T_base_flange)
        if len(poses) >= 3:
            return register_hand_eye(poses, flanges, self.board.object_points())
        return None

    def record(self, res: SessionResult, working_distance_m: float = 1.0) -> CalibrationRecord:
        """The calibration file's content for a result."""
        rec = CalibrationRecord(board=self.board)
        rec.cameras[SENSOR] = self.depth_camera
        for name in (RGB, THERMAL):
            if name not in res.refined:
                continue
            cam, ref = res.camera(name), res.refined[name]
            rec.cameras[name] = cam
            rec.camera_rms_px[name] = ref.rms_cam_px
            rec.camera_rms_mm[name] = ref.rms_cam_px * working_distance_m / np.sqrt(cam.fx * cam.fy) * 1000.0
            rec.transforms[f"T_sensor_{name}"] = ref.T_ref_cam
            rec.quality[f"rms_px_sensor_{name}"] = res.extrinsics[name].rms_px
            rec.quality[f"consistency_mm_sensor_{name}"] = res.extrinsics[name].consistency_mm
            rec.quality[f"consistency_deg_sensor_{name}"] = res.extrinsics[name].consistency_deg
            if name in res.intrinsics:  # not for intrinsics loaded from an earlier calibration
                rec.quality[f"rms_px_intrinsics_{name}"] = res.intrinsics[name].rms_px
        if SENSOR in rec.cameras and RGB in res.refined:
            rec.camera_rms_px[SENSOR] = res.refined[RGB].rms_ref_px
        if np.isfinite(res.rgb_thermal_rms_px):
            rec.quality["rms_px_rgb_thermal"] = res.rgb_thermal_rms_px
        if res.robot is not None:
            rec.transforms["T_base_sensor"] = res.robot.T_base_sensor
            for key, mm in (("robot_rms_mm", res.robot.rms_mm), ("robot_max_mm", res.robot.max_mm)):
                if np.isfinite(mm):  # a loaded registration may come without its figures
                    rec.quality[key] = mm
        return rec

    def rig(self, res: SessionResult) -> Rig:
        """The calibrated :class:`Rig` (needs a robot registration)."""
        if res.robot is None:
            raise CalibrationError("no robot registration: add touch points or hand-eye views")
        return Rig(
            self.depth_camera,
            res.camera(RGB),
            res.camera(THERMAL),
            res.refined[RGB].T_ref_cam,
            res.refined[THERMAL].T_ref_cam,
            res.robot.T_base_sensor,
        )

    def save(self, folder: str | Path) -> Path:
        """Write the session to ``folder`` (created); existing view files are overwritten."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        views: list[dict[str, Any]] = []
        for vid, v in self.views.items():
            arrays = {k: getattr(v, k) for k in _ARRAYS if getattr(v, k) is not None}
            np.savez_compressed(folder / f"{vid}.npz", **arrays)
            flange = v.T_base_flange.matrix.tolist() if v.T_base_flange is not None else None
            views.append({"id": vid, "file": f"{vid}.npz", "T_base_flange": flange})
        doc = {
            "format": FORMAT,
            "version": 1,
            "board": self.board.to_dict(),
            "depth_camera": self.depth_camera.to_dict(),
            "views": views,
            "touch_points": [
                {"view": t.view_id, "corner": t.corner, "p_base_m": list(t.p_base_m)}
                for t in self.touch_points
            ],
        }
        (folder / "session.json").write_text(json.dumps(doc, indent=1))
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> CalibrationSession:
        """Resume a session saved with :meth:`save`."""
        folder = Path(folder)
        index = folder / "session.json"
        if not index.is_file():
            raise InputFileError(folder, "not a calibration session folder (no session.json)")
        try:
            doc = json.loads(index.read_text())
        except json.JSONDecodeError as exc:
            raise InputFileError(index, f"not valid JSON ({exc})") from exc
        if doc.get("format") != FORMAT:
            raise InputFileError(index, f"field format is {doc.get('format')!r}, expected {FORMAT!r}")
        try:
            s = cls(ChessboardModel.from_dict(doc["board"]), CameraModel.from_dict(doc["depth_camera"]))
            for entry in doc["views"]:
                path = folder / entry["file"]
                if not path.is_file():
                    raise InputFileError(path, f"image file of view {entry['id']!r} is missing")
                with np.load(path) as z:
                    arrays = {k: z[k] for k in _ARRAYS if k in z.files}
                flange = entry.get("T_base_flange")
                t_bf = Transform(np.asarray(flange, float), "flange", "base") if flange is not None else None
                s.add_view(CalibrationView(str(entry["id"]), T_base_flange=t_bf, **arrays))
            for t in doc.get("touch_points", []):
                p = tuple(float(x) for x in t["p_base_m"])
                s.touch_points.append(TouchPointRecord(str(t["view"]), int(t["corner"]), p))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            raise InputFileError(index, f"bad or missing field: {exc}") from exc
        return s
