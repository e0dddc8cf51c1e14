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
from thermoteach_app.core.calibration.poses3d import PoseScene
from thermoteach_app.core.calibration.poses3d import pose_scene as build_pose_scene
from thermoteach_app.core.calibration.session import (
    CalibrationSession,
    CalibrationView,
    SessionResult,
    TouchPointRecord,
    ViewDetections,
)
from thermoteach_app.core.frames import RGB, THERMAL
from thermoteach_app.core.geometry import CameraModel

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
                c = w._step_corners(vid, step)
                if c is not None:
                    w._models[step].add(vid, c)
            w.step = doc.get("step", BOARD) if doc.get("step") in STEPS else BOARD
            w.saved_to = Path(doc["saved_to"]) if doc.get("saved_to") else None
            w.loaded = {k: CameraModel.from_dict(d) for k, d in doc.get("loaded", {}).items()}
            w.loaded_rms_px = {k: float(v) for k, v in doc.get("loaded_rms_px", {}).items()}
            w.loaded_from = Path(doc["loaded_from"]) if doc.get("loaded_from") else None
        return w

    def load_intrinsics(self, path: str | Path) -> list[str]:
        """Take the RGB and thermal intrinsics of an earlier calibration file; their steps may be skipped.

        A step without views then uses the loaded camera as it is (only its pose relative to
        the 3D sensor is calibrated); views taken in the step calibrate the intrinsics afresh.
        Returns the cameras loaded.

        Raises
        ------
        InputFileError
            The file cannot be read (:func:`read_calibration`), holds neither camera, or a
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
        if not got:
            raise InputFileError(path, "holds no rgb or thermal camera intrinsics")
        self.loaded = got
        self.loaded_rms_px = {k: float(v) for k, v in rec.camera_rms_px.items() if k in got}
        self.loaded_from = Path(path)
        self.result = None
        self.save()
        self.views_changed.emit()
        return sorted(got)

    def fixed_cameras(self) -> dict[str, CameraModel]:
        """The loaded intrinsics of every camera whose step has no views (for :meth:`CalibrationSession.compute`)."""
        return {name: cam for name, cam in self.loaded.items() if not self.views_of(INTRINSICS_STEP[name])}

    def loaded_note(self, step: str) -> str:
        """What the step uses instead of its views ("" when nothing is loaded for it)."""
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
        if (
            step == EXTRINSICS
            and rgb is not None
            and rgb.found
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
        a = self.live
        if a is None:
            return Verdict("no_frame", "no live frame yet")
        if not a.verdict.accepted:
            return a.verdict
        det = self._step_detection(a)
        assert det is not None and det.corners is not None
        k = 1 + max(
            [int(v.rsplit("_", 1)[1]) for v in self.session.views if v.startswith(self.step + "_")] or [0]
        )
        vid = f"{self.step}_{k:03d}"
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
            okr = res.robot.rms_mm <= cfg.max_residual_mm
            out.append(
                Check(
                    "robot residual",
                    res.robot.rms_mm,
                    cfg.max_residual_mm,
                    "mm",
                    okr,
                    "" if okr else "check the touch points: the TCP must be on the corner the view shows",
                )
            )
        else:
            out.append(
                Check(
                    "robot residual",
                    float("nan"),
                    cfg.max_residual_mm,
                    "mm",
                    False,
                    "take touch points in the robot step",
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
