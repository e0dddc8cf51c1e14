"""The guided calibration's model (Qt-free): steps, live assessment, captures, coverage, results.

The wizard's widgets are views over :class:`CalibrationWizard`. Heavy work (detection of a live
frame: :meth:`CalibrationWizard.analyse`; the calibration: :meth:`CalibrationSession.compute`)
is pure and runs wherever the caller puts it (the UI: a worker thread); every state change
(:meth:`apply_live`, :meth:`capture`, :meth:`delete_view`, :meth:`set_result`) happens in the
caller's thread and emits a psygnal event. The session folder is saved after each change
(``session.json``, the view files, and ``wizard.json`` with the step and which step took each
view), so a closed or crashed wizard resumes where it was.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.board3d import Board3D, detect_board_3d
from thermoteach_app.core.calibration.calibration_file import write_calibration
from thermoteach_app.core.calibration.coverage import CoverageConfig, CoverageModel, CoverageState, Verdict
from thermoteach_app.core.calibration.detect import OK, Detection, detect_rgb, detect_thermal
from thermoteach_app.core.calibration.extrinsics import rotation_angle_deg
from thermoteach_app.core.calibration.poses3d import PoseScene
from thermoteach_app.core.calibration.poses3d import pose_scene as build_pose_scene
from thermoteach_app.core.calibration.robot_registration import RegistrationResult
from thermoteach_app.core.calibration.session import (
    CalibrationSession,
    CalibrationView,
    SessionResult,
    TouchPointRecord,
    ViewDetections,
)
from thermoteach_app.core.frames import RGB, THERMAL
from thermoteach_app.core.geometry import CameraModel, Transform

BOARD, RGB_STEP, THERMAL_STEP, EXTRINSICS, ROBOT, RESULTS = (
    "board",
    "rgb",
    "thermal",
    "extrinsics",
    "robot",
    "results",
)
STEPS = (BOARD, RGB_STEP, THERMAL_STEP, EXTRINSICS, ROBOT, RESULTS)
TITLES = {
    BOARD: "Board",
    RGB_STEP: "RGB intrinsics",
    THERMAL_STEP: "Thermal intrinsics",
    EXTRINSICS: "Extrinsics",
    ROBOT: "Robot registration",
    RESULTS: "Results",
}
#: Capture steps and the camera whose coverage guides each.
CAPTURE = {RGB_STEP: RGB, THERMAL_STEP: THERMAL, EXTRINSICS: THERMAL}
#: The step that calibrates each camera's intrinsics.
INTRINSICS_STEP = {RGB: RGB_STEP, THERMAL: THERMAL_STEP}
WIZARD_FILE = "wizard.json"
#: the robot step's two methods: the TCP on board corners, or the board on the flange
TOUCH_POINTS, HAND_EYE = "touch_points", "hand_eye"
ROBOT_METHODS = (TOUCH_POINTS, HAND_EYE)


@dataclass(frozen=True)
class WizardConfig:
    """Targets of the guided calibration.

    Attributes
    ----------
    coverage:
        Coverage targets of the RGB and thermal steps. The extrinsics step needs fewer views
        (``extrinsics_views``) and no image corners (the board must fit all three images).
    extrinsics_views:
        Views the extrinsics step needs. Default 6.
    min_contrast_k:
        Heating check: the copper-plastic contrast must reach this (K). Default 5 K (the
        detector works from 2 K; 5 K leaves room for the board cooling while calibrating).
    steady_frames:
        Auto-capture takes a view when the board has been still this many frames in a row.
    max_rms_px, max_consistency_mm, max_residual_mm:
        Results thresholds: camera RMS (px), extrinsic consistency (mm), robot residual (mm).
        Defaults 0.5 px, 1 mm, 2 mm.
    min_touch_points:
        Touch points the robot step needs. Default 6.
    min_hand_eye_views, hand_eye_spread_deg, hand_eye_similar_deg, hand_eye_similar_m:
        Hand-eye (board on the flange): flange poses the robot step needs (default 8), the
        rotation each of two independent axes must span (default 20 degrees: Tsai's and Shah's
        solutions degrade with small rotations), and how far a new pose must be from every
        pose taken (rotation 5 degrees or translation 20 mm).
    working_distance_m:
        Distance (m) at which px errors are given in mm.
    """

    coverage: CoverageConfig = field(default_factory=CoverageConfig)
    extrinsics_views: int = 6
    min_contrast_k: float = 5.0
    steady_frames: int = 2
    max_rms_px: float = 0.5
    max_consistency_mm: float = 1.0
    max_residual_mm: float = 2.0
    min_touch_points: int = 6
    min_hand_eye_views: int = 8
    hand_eye_spread_deg: float = 20.0
    hand_eye_similar_deg: float = 5.0
    hand_eye_similar_m: float = 0.02
    working_distance_m: float = 1.0


@dataclass
class LiveFrame:
    """One live capture of the three sensors (images as in :class:`CalibrationView`)."""

    rgb: NDArray[np.uint8] | None
    thermal_c: NDArray[np.float32] | None
    intensity: NDArray[np.uint8] | None
    depth_m: NDArray[np.float32] | None


@dataclass
class LiveAssessment:
    """A live frame, its detections and the verdict for the current step."""

    frame: LiveFrame
    rgb: Detection | None
    thermal: Detection | None
    board3d: Board3D | None
    contrast_k: float
    verdict: Verdict = field(default_factory=lambda: Verdict(OK))
    step: str = ""


@dataclass(frozen=True)
class Check:
    """One figure of the results against its threshold, with advice when it fails."""

    name: str
    value: float
    threshold: float
    unit: str
    ok: bool
    advice: str = ""


def board_contrast_k(
    thermal_c: NDArray, corners: NDArray[np.float64] | None, board: ChessboardModel
) -> float:
    """Apparent temperature of the plastic squares minus the copper squares (K), at the square centres.

    Without corners: the frame's robust range (99th - 1st percentile), an upper bound.
    """
    from thermoteach_app.core.calibration.detect import thermal_contrast_k

    if corners is None:
        return thermal_contrast_k(thermal_c)
    from scipy.ndimage import map_coordinates

    g = np.asarray(corners).reshape(board.rows, board.cols, 2)
    centres = 0.25 * (g[:-1, :-1] + g[1:, :-1] + g[:-1, 1:] + g[1:, 1:]).reshape(-1, 2)
    r, c = np.mgrid[0 : board.rows - 1, 0 : board.cols - 1]
    copper = ((r + c).ravel() % 2) == board.copper_parity
    vals = map_coordinates(np.asarray(thermal_c, float), [centres[:, 1], centres[:, 0]], order=1)
    return float(np.median(vals[~copper]) - np.median(vals[copper]))


class CalibrationWizard:
    """The state of a guided calibration over a :class:`CalibrationSession` saved in ``folder``.

    Parameters
    ----------
    folder:
        Session folder (created; an existing wizard session there is resumed by :meth:`open`).
    board, depth_camera:
        The board and the 3D sensor's factory model.
    nominal:
        ``"rgb"``, ``"thermal"`` -> a nominal model of that camera (image size, lens field of
        view) for the coverage's board poses.
    """

    step_changed = Signal(str)
    live_changed = Signal()
    views_changed = Signal()
    result_changed = Signal()

    def __init__(
        self,
        folder: str | Path,
        board: ChessboardModel,
        depth_camera: CameraModel,
        nominal: dict[str, CameraModel],
        cfg: WizardConfig | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.cfg = cfg or WizardConfig()
        self.session = CalibrationSession(board, depth_camera)
        self.nominal = nominal
        self.step = BOARD
        self.view_steps: dict[str, str] = {}
        self.live: LiveAssessment | None = None
        self._previous: dict[str, NDArray[np.float64] | None] = {}
        self._steady = 0
        self.result: SessionResult | None = None
        self.result_error = ""
        self.saved_to: Path | None = None
        #: intrinsics loaded from an earlier calibration ("rgb", "thermal"), and the file
        self.loaded: dict[str, CameraModel] = {}
        self.loaded_rms_px: dict[str, float] = {}
        self.loaded_from: Path | None = None
        #: a robot registration loaded with them (T_base_sensor, its RMS and max in mm)
        self.loaded_robot: Transform | None = None
        self.loaded_robot_mm: tuple[float, float] = (float("nan"), float("nan"))
        #: how the robot step registers the robot: "touch_points" or "hand_eye"
        self.robot_method = TOUCH_POINTS
        self._corner_cache: dict[int, dict[str, float]] = {}
        self._models = self._new_models()

    # -- construction, persistence --------------------------------------------------------
    def _new_models(self) -> dict[str, CoverageModel]:
        cov = self.cfg.coverage
        ext = CoverageConfig(
            grid=cov.grid, min_points_per_cell=0, tilt_target_deg=cov.tilt_target_deg * 0.6,
            distance_span_m=0.1, min_views=self.cfg.extrinsics_views,
            similar_frac=cov.similar_frac, similar_deg=cov.similar_deg, max_motion_px=cov.max_motion_px,
        )  # fmt: skip
        return {
            s: CoverageModel(self.nominal[CAPTURE[s]], self.session.board, ext if s == EXTRINSICS else cov,
                             self.cfg.working_distance_m)
            for s in CAPTURE
        }  # fmt: skip

    @property
    def board(self) -> ChessboardModel:
        return self.session.board

    def set_board(self, board: ChessboardModel) -> None:
        """Change the board (only before the first view)."""
        if self.session.views:
            raise ValueError("the board cannot change once views are taken: start a new session")
        self.session = CalibrationSession(board, self.session.depth_camera)
        self._models = self._new_models()
        self.views_changed.emit()

    def save(self) -> None:
        self.session.save(self.folder)
        for f in self.folder.glob("*.npz"):  # views deleted since the last save
            if f.stem not in self.session.views:
                f.unlink()
        doc = {
            "step": self.step,
            "view_steps": self.view_steps,
            "saved_to": str(self.saved_to or ""),
            "loaded_from": str(self.loaded_from or ""),
            "loaded": {k: c.to_dict() for k, c in self.loaded.items()},
            "loaded_rms_px": self.loaded_rms_px,
            "loaded_robot": None if self.loaded_robot is None else self.loaded_robot.to_dict(),
            "loaded_robot_mm": list(self.loaded_robot_mm),
            "robot_method": self.robot_method,
        }
        (self.folder / WIZARD_FILE).write_text(json.dumps(doc, indent=1))

    @classmethod
    def open(
        cls,
        folder: str | Path,
        board: ChessboardModel,
        depth_camera: CameraModel,
        nominal: dict[str, CameraModel],
        cfg: WizardConfig | None = None,
    ) -> CalibrationWizard:
        """Resume the wizard saved in ``folder``, or start a new one there."""
        folder = Path(folder)
        w = cls(folder, board, depth_camera, nominal, cfg)
        if (folder / WIZARD_FILE).is_file() and (folder / "session.json").is_file():
            doc = json.loads((folder / WIZARD_FILE).read_text())
            w.session = CalibrationSession.load(folder)
            w._models = w._new_models()
            w.view_steps = {k: v for k, v in doc.get("view_steps", {}).items() if k in w.session.views}
            for vid, step in w.view_steps.items():
                if step not in CAPTURE:  # hand-eye views: the robot step keeps no coverage
                    continue
                c = w._step_corners(vid, step)
                if c is not None:
                    w._models[step].add(vid, c)
            w.step = doc.get("step", BOARD) if doc.get("step") in STEPS else BOARD
            w.saved_to = Path(doc["saved_to"]) if doc.get("saved_to") else None
            w.loaded = {k: CameraModel.from_dict(d) for k, d in doc.get("loaded", {}).items()}
            w.loaded_rms_px = {k: float(v) for k, v in doc.get("loaded_rms_px", {}).items()}
            w.loaded_from = Path(doc["loaded_from"]) if doc.get("loaded_from") else None
            if doc.get("loaded_robot"):
                w.loaded_robot = Transform.from_dict(doc["loaded_robot"])
                rms, mx = doc.get("loaded_robot_mm", [float("nan")] * 2)
                w.loaded_robot_mm = (float(rms), float(mx))
            if doc.get("robot_method") in ROBOT_METHODS:
                w.robot_method = doc["robot_method"]
        return w

    def load_calibration(self, path: str | Path) -> list[str]:
        """Take the intrinsics and robot registration of an earlier calibration file.

        Their steps may then be skipped.
        A camera step without views then uses the loaded camera as it is (only its pose
        relative to the 3D sensor is calibrated); views taken in the step calibrate the
        intrinsics afresh. A loaded ``T_base_sensor`` stands in for the robot step while it
        has no touch points or flange poses: it stays valid as long as neither the 3D sensor
        nor the robot's base has moved (the cameras are calibrated relative to the 3D sensor).
        Returns what was loaded (``"rgb"``, ``"thermal"``, ``"robot"``).

        Raises
        ------
        InputFileError
            The file cannot be read (:func:`read_calibration`), holds none of them, or a
            camera's image size is not this cell's (the message names the file and both sizes).
        """
        from thermoteach_app.core.calibration.calibration_file import read_calibration
        from thermoteach_app.errors import InputFileError

        rec = read_calibration(path)
        got = {}
        for name in (RGB, THERMAL):
            cam = rec.cameras.get(name)
            if cam is None:
                continue
            want = self.nominal[name]
            if (cam.width, cam.height) != (want.width, want.height):
                raise InputFileError(
                    path,
                    f"its {name} camera is {cam.width}x{cam.height}, this cell's is {want.width}x{want.height}",
                )
            got[name] = cam
        robot = rec.transforms.get("T_base_sensor")
        if not got and robot is None:
            raise InputFileError(path, "holds no rgb or thermal camera intrinsics and no robot registration")
        self.loaded = got
        self.loaded_rms_px = {k: float(v) for k, v in rec.camera_rms_px.items() if k in got}
        self.loaded_robot = robot
        nan = float("nan")
        self.loaded_robot_mm = (
            float(rec.quality.get("robot_rms_mm", nan)),
            float(rec.quality.get("robot_max_mm", nan)),
        )
        self.loaded_from = Path(path)
        self.result = None
        self.save()
        self.views_changed.emit()
        return sorted(got) + ([] if robot is None else ["robot"])

    def fixed_cameras(self) -> dict[str, CameraModel]:
        """The loaded intrinsics of every camera whose step has no views (for :meth:`CalibrationSession.compute`)."""
        return {name: cam for name, cam in self.loaded.items() if not self.views_of(INTRINSICS_STEP[name])}

    def loaded_note(self, step: str) -> str:
        """What the step uses instead of its views ("" when nothing is loaded for it)."""
        if step == ROBOT:
            if self.loaded_robot is None:
                return ""
            rms = self.loaded_robot_mm[0]
            fig = f", residual {rms:.2f} mm" if np.isfinite(rms) else ""
            if self._robot_data():
                return (
                    f"robot registration loaded from {self.loaded_from}{fig}; the one taken here replaces it"
                )
            return (
                f"robot registration loaded from {self.loaded_from}{fig}: Next skips this step "
                "(valid while neither the 3D sensor nor the robot has moved)"
            )
        name = CAPTURE.get(step)
        if step == EXTRINSICS or name not in self.loaded:
            return ""
        rms = self.loaded_rms_px.get(name)
        fig = f", RMS {rms:.3f} px" if rms is not None else ""
        if self.views_of(step):
            return f"{name} intrinsics loaded from {self.loaded_from}{fig}; the views taken here replace them"
        return f"{name} intrinsics loaded from {self.loaded_from}{fig}: Next skips this step"

    # -- live frames ------------------------------------------------------------------------
    def analyse(self, frame: LiveFrame, step: str | None = None) -> LiveAssessment:
        """Detect the board in the images ``step`` needs (pure; safe on a worker thread).

        The board and thermal steps look at the thermal image, the RGB step at the RGB image;
        the extrinsics step at all three (the RGB and 3D sensor only once the thermal camera
        found the board: a failed detection is the slow case).
        """
        step = step or self.step
        b, cfg = self.session.board, self.session.detection
        rgb = th = b3 = None
        if frame.thermal_c is not None and step in (BOARD, THERMAL_STEP, EXTRINSICS):
            th = detect_thermal(frame.thermal_c, b, cfg)
        if frame.rgb is not None and (
            step == RGB_STEP or (step == EXTRINSICS and th is not None and th.found)
        ):
            rgb = detect_rgb(frame.rgb, b, cfg)
        hand_eye = step == ROBOT and self.robot_method == HAND_EYE
        if (
            (hand_eye or (step == EXTRINSICS and rgb is not None and rgb.found))
            and frame.intensity is not None
            and frame.depth_m is not None
        ):
            b3 = detect_board_3d(frame.intensity, frame.depth_m, self.session.depth_camera, b, cfg)
        contrast = 0.0
        if frame.thermal_c is not None:
            contrast = board_contrast_k(frame.thermal_c, th.corners if th is not None else None, b)
        return LiveAssessment(frame, rgb, th, b3, contrast, step=step)

    def _step_detection(self, a: LiveAssessment) -> Detection | None:
        return a.rgb if CAPTURE.get(self.step) == RGB else a.thermal

    def apply_live(self, a: LiveAssessment) -> LiveAssessment:
        """Take ``a`` as the live frame: judge it for the current step, track steadiness, emit.

        A frame analysed for another step (the technician moved on meanwhile) is dropped.
        """
        if a.step and a.step != self.step:
            return a
        if self.step in CAPTURE:
            det = self._step_detection(a)
            prev = self._previous.get(self.step)
            if det is None:
                a.verdict = Verdict("no_image", "this camera delivers no image")
            else:
                a.verdict = self._models[self.step].assess(det, prev)
                if a.verdict.accepted and self.step == EXTRINSICS and not (a.board3d and a.board3d.found):
                    reason = a.board3d.reason if a.board3d else "no 3D sensor images"
                    a.verdict = Verdict("not_in_3d", f"the 3D sensor does not see the whole board: {reason}")
                if a.verdict.accepted and self.step == EXTRINSICS and not (a.rgb and a.rgb.found):
                    a.verdict = Verdict("not_in_rgb", "the RGB camera does not see the whole board")
            self._previous[self.step] = det.corners if det is not None and det.found else None
            still = det is not None and det.found and a.verdict.code != "moving"
            self._steady = self._steady + 1 if still else 0
        elif self.step == ROBOT and self.robot_method == HAND_EYE:
            b3 = a.board3d
            a.verdict = (
                Verdict(OK, "the 3D sensor sees the board")
                if b3 is not None and b3.found
                else Verdict("not_in_3d", "the 3D sensor does not see the whole board: "
                             + (b3.reason if b3 is not None else "no 3D sensor images"))
            )  # fmt: skip
        self.live = a
        self.live_changed.emit()
        return a

    def auto_capture_ready(self) -> bool:
        """The board has been still for ``steady_frames`` frames and the pose is new."""
        return self.live is not None and self.live.verdict.accepted and self._steady >= self.cfg.steady_frames

    def capture(self) -> Verdict:
        """Add the live frame as a view of the current step, if its verdict allows; saves the session."""
        if self.step not in CAPTURE:
            return Verdict("wrong_step", "views are captured in the RGB, thermal and extrinsics steps")
        refused = self._live_refusal()
        if refused is not None:
            return refused
        a = self.live
        assert a is not None
        det = self._step_detection(a)
        assert det is not None and det.corners is not None
        vid = self._new_view_id(self.step)
        f = a.frame
        self.session.add_view(CalibrationView(vid, f.rgb, f.thermal_c, f.intensity, f.depth_m))
        if a.board3d is not None:  # all three detected already: no need to detect again
            self.session.cache_detections(vid, ViewDetections(a.rgb, a.thermal, a.board3d))
        self.view_steps[vid] = self.step
        self._models[self.step].add(vid, det.corners)
        self._previous[self.step] = None  # the same frame again would be "too similar" anyway
        self._steady = 0
        self.result = None
        self.save()
        self.views_changed.emit()
        return Verdict(OK, f"view {vid} taken")

    def _live_refusal(self) -> Verdict | None:
        """Why the live frame cannot be captured (no frame, or its verdict), or None."""
        if self.live is None:
            return Verdict("no_frame", "no live frame yet")
        return None if self.live.verdict.accepted else self.live.verdict

    def _new_view_id(self, step: str) -> str:
        """The next free view id of ``step`` ("rgb_007", "robot_003")."""
        k = 1 + max([int(v.rsplit("_", 1)[1]) for v in self.session.views if v.startswith(step + "_")] or [0])
        return f"{step}_{k:03d}"

    def delete_view(self, view_id: str) -> None:
        """Remove a view (its coverage and touch points go with it); results are recomputed on demand."""
        self.session.delete_view(view_id)
        step = self.view_steps.pop(view_id, None)
        if step in self._models:
            self._models[step].remove(view_id)
        self.result = None
        self.save()
        self.views_changed.emit()

    def _step_corners(self, view_id: str, step: str) -> NDArray[np.float64] | None:
        d = self.session.detections(view_id)
        det = d.rgb if CAPTURE[step] == RGB else d.thermal
        return det.corners if det is not None and det.found else None

    def step_errors(self, step: str) -> dict[str, float]:
        """Per-view RMS (px) of an intrinsic calibration over the step camera's views (pure; may run on a worker).

        Empty with fewer than 4 detected views.
        """
        from thermoteach_app.core.calibration.intrinsics import calibrate_intrinsics

        name = CAPTURE[step]
        corners, size = {}, None
        for vid in list(self.session.views):
            d = self.session.detections(vid)
            det = d.rgb if name == RGB else d.thermal
            if det is not None and det.found:
                corners[vid], size = det.corners, det.image_size
        if len(corners) < 4 or size is None:
            return {}
        res = calibrate_intrinsics(corners, self.board, size, name, self.session.intrinsics_cfg)
        return res.per_view_rms_px

    def views_of(self, step: str) -> list[str]:
        return [v for v, s in self.view_steps.items() if s == step]

    def coverage(self, step: str | None = None) -> CoverageState:
        return self._models[step or self.step].state()

    # -- touch points ---------------------------------------------------------------------
    def add_touch_point(self, view_id: str, corner: int, p_base_m: tuple[float, float, float]) -> None:
        """The TCP (base frame, m) on corner ``corner`` (board order) of extrinsics view ``view_id``."""
        if view_id not in self.session.views:
            raise KeyError(f"no view {view_id!r}")
        if not 0 <= corner < self.board.n_corners:
            raise ValueError(f"corner {corner} is not one of the board's {self.board.n_corners}")
        b3 = self.session.detections(view_id).board3d
        if b3 is None or not b3.found:
            raise ValueError(f"view {view_id}: the 3D sensor did not see the board; pick an extrinsics view")
        self.session.touch_points.append(TouchPointRecord(view_id, corner, tuple(map(float, p_base_m))))  # type: ignore[arg-type]
        self.result = None
        self.save()
        self.views_changed.emit()

    def remove_touch_point(self, index: int) -> None:
        del self.session.touch_points[index]
        self.result = None
        self.save()
        self.views_changed.emit()

    # -- hand-eye: the board on the flange ------------------------------------------------------
    def set_robot_method(self, method: str) -> None:
        """``"touch_points"`` or ``"hand_eye"``; the data of both are kept, the chosen one is used."""
        if method not in ROBOT_METHODS:
            raise ValueError(f"robot registration is one of {', '.join(ROBOT_METHODS)}, not {method!r}")
        self.robot_method = method
        self.live = None
        self.result = None
        self.save()
        self.views_changed.emit()

    def flange_poses(self) -> dict[str, Transform]:
        """The hand-eye views' robot poses (view id -> ``T_base_flange``)."""
        return {
            vid: v.T_base_flange
            for vid, v in self.session.views.items()
            if self.view_steps.get(vid) == ROBOT and v.T_base_flange is not None
        }

    def capture_flange(self, T_base_flange: Transform) -> Verdict:  # noqa: N803
        """Add the live frame, with the robot's pose ``T_base_flange``, as a hand-eye view.

        ``T_base_flange`` is the flange or TCP in the base frame. Refused when the 3D sensor
        does not see the board or the pose is too close to one already taken. Only the 3D
        sensor's images are kept.
        """
        if self.step != ROBOT or self.robot_method != HAND_EYE:
            return Verdict("wrong_step", "flange poses are captured in the robot step, method hand-eye")
        refused = self._live_refusal()
        if refused is not None:
            return refused
        a = self.live
        assert a is not None
        cfg = self.cfg
        for vid, pose in self.flange_poses().items():
            rot = rotation_angle_deg(pose, T_base_flange)
            move = float(np.linalg.norm(pose.translation - T_base_flange.translation))
            if rot < cfg.hand_eye_similar_deg and move < cfg.hand_eye_similar_m:
                return Verdict(
                    "similar",
                    f"too close to view {vid} ({rot:.1f} degrees, {1000 * move:.0f} mm): turn the flange "
                    f"by {cfg.hand_eye_similar_deg:g} degrees or move it by {1000 * cfg.hand_eye_similar_m:.0f} mm",
                )
        vid = self._new_view_id(ROBOT)
        f = a.frame
        pose = Transform(T_base_flange.matrix, "flange", "base")
        self.session.add_view(CalibrationView(vid, None, None, f.intensity, f.depth_m, pose))
        self.session.cache_detections(vid, ViewDetections(None, None, a.board3d))
        self.view_steps[vid] = ROBOT
        self.result = None
        self.save()
        self.views_changed.emit()
        return Verdict(OK, f"view {vid} taken")

    def hand_eye_spread_deg(self) -> tuple[float, float]:
        """How far the flange poses turn about their two best-spread independent axes (degrees).

        The rotations relative to the first pose, as rotation vectors, summarised by their
        principal spreads: the largest and second largest (twice the standard deviation).
        A hand-eye registration is determined only when both are large.
        """
        from scipy.spatial.transform import Rotation

        poses = list(self.flange_poses().values())
        if len(poses) < 3:
            return (0.0, 0.0)
        r0 = Rotation.from_matrix(poses[0].rotation)
        vecs = np.degrees(
            np.array([(r0.inv() * Rotation.from_matrix(p.rotation)).as_rotvec() for p in poses])
        )
        sv = np.linalg.svd(vecs - vecs.mean(axis=0), compute_uv=False) / np.sqrt(len(vecs))
        return (float(2 * sv[0]), float(2 * sv[1]))

    def _robot_data(self) -> bool:
        """Whether the chosen robot method has data of its own (touch points or flange poses)."""
        if self.robot_method == HAND_EYE:
            return bool(self.flange_poses())
        return bool(self.session.touch_points)

    # -- steps ----------------------------------------------------------------------------
    def blocker(self, step: str | None = None) -> str:
        """Why Next is disabled on ``step`` ("" when it may advance)."""
        step = step or self.step
        if step == BOARD:
            if self.live is None or self.live.thermal is None:
                return "waiting for a thermal frame for the heating check"
            if self.live.contrast_k < self.cfg.min_contrast_k:
                return (
                    f"heating check: copper-plastic contrast {self.live.contrast_k:.1f} K, need "
                    f"{self.cfg.min_contrast_k:.0f} K: switch the heater on and wait"
                )
            return ""
        if step in CAPTURE:
            if step != EXTRINSICS and CAPTURE[step] in self.loaded and not self.views_of(step):
                return ""  # its loaded intrinsics stand in
            st = self.coverage(step)
            return "" if st.complete else "coverage not reached: " + "; ".join(st.missing)
        if step == ROBOT:
            if self.loaded_robot is not None and not self._robot_data():
                return ""  # the loaded registration stands in
            if self.robot_method == HAND_EYE:
                n, need = len(self.flange_poses()), self.cfg.min_hand_eye_views
                if n < need:
                    return f"{n} of {need} flange poses"
                first, second = self.hand_eye_spread_deg()
                want = self.cfg.hand_eye_spread_deg
                if second < want:
                    axis = "about another axis" if first >= want else "further"
                    return (
                        f"the flange poses turn {first:.0f} and {second:.0f} degrees about their two main "
                        f"axes, need {want:g}: turn the board {axis}"
                    )
                return ""
            n = len(self.session.touch_points)
            if n < self.cfg.min_touch_points:
                return f"{n} of {self.cfg.min_touch_points} touch points"
            return ""
        return ""

    def go_to(self, step: str, override: bool = False) -> None:
        """Move to ``step``; forward past a blocked step only with ``override`` (an expert's choice)."""
        if step not in STEPS:
            raise ValueError(f"no step {step!r}")
        here, there = STEPS.index(self.step), STEPS.index(step)
        if there > here and not override:
            for s in STEPS[here:there]:
                why = self.blocker(s)
                if why:
                    raise ValueError(f"{TITLES[s]}: {why}")
        self.step = step
        self._steady = 0
        self.live = None
        self.save()
        self.step_changed.emit(step)

    def next(self, override: bool = False) -> None:
        i = STEPS.index(self.step)
        if i + 1 < len(STEPS):
            self.go_to(STEPS[i + 1], override)

    def back(self) -> None:
        i = STEPS.index(self.step)
        if i > 0:
            self.go_to(STEPS[i - 1])

    # -- results ----------------------------------------------------------------------------
    def pose_scene(self) -> PoseScene:
        """The boards of the views taken and the cameras, 3D sensor frame (the wizard's 3D view).

        Boards where the 3D sensor's detection of the view is known (detections are never run
        here: a view taken live carries its own); the RGB and thermal frustums once the session
        is computed (their refined poses).
        """
        s = self.session
        poses = {}
        for vid in s.views:
            det = s.cached_detections(vid)
            b3 = None if det is None else det.board3d
            if b3 is not None and b3.T_sensor_board is not None:
                poses[vid] = b3.T_sensor_board
        cameras = {}
        if self.result is not None:
            cameras = {name: (ref.camera, ref.T_ref_cam) for name, ref in self.result.refined.items()}
        return build_pose_scene(s.board, s.depth_camera, poses, cameras)

    def computation(self) -> Callable[[], SessionResult]:
        """The calibration as a job for a worker thread (it works on a copy of the session).

        Loaded intrinsics stand in for camera steps without views; the robot is registered
        with the chosen method only (the other method's data are left out), and a loaded
        registration stands in when that method has no data.
        """
        from dataclasses import replace

        session, fixed = self.session.copy(), self.fixed_cameras()
        if self.robot_method == HAND_EYE:
            session.touch_points = []
        else:
            session.views = {k: replace(v, T_base_flange=None) for k, v in session.views.items()}
        loaded = None
        if self.loaded_robot is not None and not self._robot_data():
            loaded = RegistrationResult(
                self.loaded_robot, np.zeros(0), "loaded", summary_mm=self.loaded_robot_mm
            )

        def run() -> SessionResult:
            res = session.compute(fixed=fixed)
            if res.robot is None and loaded is not None:
                res.robot = loaded
            return res

        return run

    def set_result(self, result: SessionResult | None, error: str = "") -> None:
        self.result, self.result_error = result, error
        self.result_changed.emit()

    def checks(self) -> list[Check]:
        """Each figure of the result against its threshold, with advice."""
        res, cfg = self.result, self.cfg
        if res is None:
            return []
        out = []
        for name in (RGB, THERMAL):
            if name not in res.refined:
                out.append(
                    Check(
                        f"{name} RMS",
                        float("nan"),
                        cfg.max_rms_px,
                        "px",
                        False,
                        f"no {name} calibration: take views in its step",
                    )
                )
                continue
            cam, ref = res.camera(name), res.refined[name]
            mm = ref.rms_cam_px * cfg.working_distance_m / np.sqrt(cam.fx * cam.fy) * 1000.0
            ok = ref.rms_cam_px <= cfg.max_rms_px
            out.append(
                Check(
                    f"{name} RMS",
                    ref.rms_cam_px,
                    cfg.max_rms_px,
                    "px",
                    ok,
                    "" if ok else "delete the views with the largest error, hold the board still",
                )
            )
            out.append(
                Check(
                    f"{name} RMS at {cfg.working_distance_m:g} m",
                    mm,
                    cfg.max_rms_px * cfg.working_distance_m / np.sqrt(cam.fx * cam.fy) * 1000,
                    "mm",
                    ok,
                )
            )
            err = self._corner_error(name)
            if np.isfinite(err):
                oke = err <= cfg.max_rms_px
                out.append(
                    Check(
                        f"{name} model error at the image corners",
                        err,
                        cfg.max_rms_px,
                        "px",
                        oke,
                        "" if oke else "take more views near the image corners",
                    )
                )
            cons = res.extrinsics[name].consistency_mm
            okc = cons <= cfg.max_consistency_mm
            out.append(
                Check(
                    f"{name} extrinsic consistency",
                    cons,
                    cfg.max_consistency_mm,
                    "mm",
                    okc,
                    "" if okc else "take more extrinsics views, tilted, with the board still",
                )
            )
        if res.robot is not None:
            okr = bool(res.robot.rms_mm <= cfg.max_residual_mm)
            advice = {
                "touch_points": "check the touch points: the TCP must be on the corner the view shows",
                "hand_eye": "take more flange poses, turned further about two axes, with the board still",
                "loaded": f"the registration loaded from {self.loaded_from} is poor: register the robot again",
            }.get(res.robot.method, "")
            name = "robot residual" + (" (loaded)" if res.robot.method == "loaded" else "")
            out.append(Check(name, res.robot.rms_mm, cfg.max_residual_mm, "mm", okr, "" if okr else advice))
        else:
            out.append(
                Check(
                    "robot residual",
                    float("nan"),
                    cfg.max_residual_mm,
                    "mm",
                    False,
                    "take touch points or flange poses in the robot step",
                )
            )
        return out  # fmt: skip

    def _corner_error(self, name: str) -> float:
        """One-sigma projection uncertainty (px) of camera ``name``'s intrinsics at the worst image corner."""
        from thermoteach_app.core.calibration.uncertainty import model_error_map

        if self.result is None or name not in self.result.intrinsics:
            return float("nan")
        cache = self._corner_cache.setdefault(id(self.result), {})
        if name not in cache:
            intr = self.result.intrinsics[name]
            try:
                m = model_error_map(
                    intr.corners,
                    intr.poses,
                    self.board,
                    intr.camera,
                    self.cfg.working_distance_m,
                    self.session.intrinsics_cfg.fix_k3,
                )
                cache[name] = m.corner_px
            except ValueError:
                cache[name] = float("nan")
        return cache[name]

    def save_calibration(self, path: str | Path) -> Path:
        """Write the result as the core's calibration YAML and record it in the session."""
        if self.result is None:
            raise ValueError("nothing to save: compute the results first")
        rec = self.session.record(self.result, self.cfg.working_distance_m)
        out = write_calibration(path, rec)
        self.saved_to = Path(out)
        self.save()
        return out
