"""After a take: contact path, robot path and its checks, and the scene the editor shows (Qt-free).

:func:`process_take` is what the app runs on a worker thread when the technician presses
Stop: ``estimate_contact_path`` over the session's recording (progress per frame, cancellable),
then the robot planner and its checks (docs/robot.md), each saved into the session, then
:func:`edit_scene`, the arrays of the 3D editor. It is synchronous; cancelling is cooperative
(``cancelled()`` is polled after each frame).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from psygnal import Signal

from thermoteach_app.core.contact_path import ContactPath
from thermoteach_app.core.frames import Label
from thermoteach_app.core.teach_session import TeachSession
from thermoteach_app.errors import ThermoTeachError

#: Progress callback: (stage, done, total or None). Stages: "contact path", "robot path", "scene".
StageProgress = Callable[[str, int, int | None], None]


class ProcessingCancelled(ThermoTeachError):
    """The technician cancelled the processing."""


class ProcessingError(ThermoTeachError):
    """The take cannot become a robot path (too few contact points, no plan)."""


@dataclass(frozen=True)
class ProcessingConfig:
    """How a take is processed.

    Attributes
    ----------
    method:
        Estimator method (``EstimatorConfig.method``).
    segmentation:
        ``"auto"`` (the recording's truth labels when every frame has them, i.e. a simulated
        take; the classical segmentation otherwise), ``"classical"``, ``"truth"`` or
        ``"network"`` (the shipped RandLA-Net; live, :func:`live_segmentation`).
    robot_model:
        UR model the path is planned for.
    plan:
        Planning parameters (``PlanConfig``; None: the defaults).
    """

    method: str = "divergence"
    segmentation: str = "auto"
    robot_model: str = "ur5e"
    plan: Any = None


@dataclass
class EditScene:
    """What the 3D editor draws, in the robot base frame (metres).

    Attributes
    ----------
    object_points_m, object_temperature_c:
        (N, 3) object points of the last frame with a contact and their temperatures (C):
        the heat trace as it was when the finger left.
    frame_index:
        The frame they come from (-1: none).
    contact_points_m, contact_confidence:
        (M, 3) contact points and (M,) confidences in [0, 1].
    waypoints_m:
        (K, 3) robot path TCP positions.
    waypoint_ok:
        (K,) True where the waypoint passes every check.
    failures:
        Waypoint index -> reasons ("check: detail").
    """

    object_points_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    object_temperature_c: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    frame_index: int = -1
    contact_points_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    contact_confidence: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    waypoints_m: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    waypoint_ok: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    failures: dict[int, list[str]] = field(default_factory=dict)


@dataclass
class TakeResult:
    """The outcome of :func:`process_take`; ``problem`` says why there is no robot path (else None)."""

    contact_path: ContactPath | None
    robot_path: Any
    report: Any
    scene: EditScene
    problem: str | None = None


def choose_segmentation(recording: Any, requested: str = "auto") -> str:
    """The segmentation to use: ``requested``, or for ``"auto"`` truth when every frame has truth labels."""
    if requested != "auto":
        return requested
    n = len(recording)
    return "truth" if n > 0 and recording.frames_with_truth == n and _has_labels(recording) else "classical"


def live_segmentation(requested: str = "auto") -> str:
    """The live stages' segmentation for a take processed with ``requested``.

    ``"auto"`` and ``"truth"`` give ``"truth"`` (the simulator's labels where a frame has them,
    the classical segmentation where not: the rule of :func:`choose_segmentation` frame by
    frame); ``"classical"`` and ``"network"`` themselves.
    """
    if requested in ("classical", "network"):
        return requested
    if requested in ("auto", "truth"):
        return "truth"
    raise ValueError(f"unknown segmentation {requested!r}: auto, classical, truth or network")


def _has_labels(recording: Any) -> bool:
    truth = recording.truth(0)
    return truth is not None and truth.labels is not None


def process_take(
    session: TeachSession,
    config: ProcessingConfig | None = None,
    *,
    progress: StageProgress | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> TakeResult:
    """Contact path, robot path and checks of the session's recording, saved into the session.

    Raises
    ------
    ProcessingCancelled
        ``cancelled()`` returned True (nothing is saved).
    RecordingError
        The recording cannot be read.
    """
    from thermoteach_app.core.estimator.config import EstimatorConfig
    from thermoteach_app.core.estimator.source import estimate_contact_path

    cfg = config or ProcessingConfig()
    rec = session.open_recording()
    segmentation = choose_segmentation(rec, cfg.segmentation)

    def on_frame(done: int, total: int | None) -> None:
        if cancelled is not None and cancelled():
            raise ProcessingCancelled("processing cancelled")
        if progress is not None:
            progress("contact path", done, total)

    session.log(f"processing {len(rec)} frames ({cfg.method}, {segmentation} segmentation)")
    try:
        contact = estimate_contact_path(
            rec,
            EstimatorConfig(method=cfg.method),
            segmentation=segmentation,
            recording=str(session.recording_dir),
            progress=on_frame,
        )
    except ValueError as exc:
        raise ProcessingError(f"{session.recording_dir}: {exc}") from None
    if cancelled is not None and cancelled():
        raise ProcessingCancelled("processing cancelled")
    session.set_contact_path(contact)
    session.log(f"contact path: {len(contact)} points, {len(contact.gaps)} frames without contact")
    if progress is not None:
        progress("robot path", 0, 1)
    robot_path, report, problem = plan_and_check(contact, cfg)
    if robot_path is not None:
        session.set_robot_path(robot_path, report)
        session.log(f"robot path: {len(robot_path)} waypoints; {report.summary()}")
    else:
        session.set_robot_path(None)
        session.log(f"no robot path: {problem}")
    if progress is not None:
        progress("scene", 0, 1)
    scene = edit_scene(rec, contact, robot_path, report, segmentation)
    return TakeResult(contact, robot_path, report, scene, problem)


def plan_and_check(
    contact: ContactPath, config: ProcessingConfig | None = None
) -> tuple[Any, Any, str | None]:
    """(robot path, check report, None), or (None, None, why) when no path can be planned."""
    from thermoteach_app.core.estimator.reasons import shortfall_reason
    from thermoteach_app.core.robot.planner import DEFAULT_PLAN, plan_from_contact_path

    cfg = config or ProcessingConfig()
    if len(contact) < 2:
        # the estimator's own account of where the frames were lost, as process prints it
        why = shortfall_reason(contact) or "was the finger on the object while recording?"
        return (
            None,
            None,
            f"the estimator found {len(contact)} contact point(s); a robot path needs at least 2: {why}",
        )
    try:
        path = plan_from_contact_path(contact, cfg.robot_model, cfg.plan or DEFAULT_PLAN)
    except ValueError as exc:
        return None, None, f"cannot plan a robot path: {exc}"
    return path, path.check(), None


def edit_scene(
    recording: Any,
    contact: ContactPath | None,
    robot_path: Any = None,
    report: Any = None,
    segmentation: str = "auto",
) -> EditScene:
    """The arrays of the 3D editor (base frame): object cloud, contact points, waypoints and checks."""
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.segmentation import segment

    scene = EditScene()
    rig = recording.rig
    T = rig.T_base_sensor  # noqa: N806
    if contact is not None and len(contact) > 0:
        scene.contact_points_m = T.apply(contact.positions_sensor_m)
        scene.contact_confidence = contact.confidence.copy()
        index = int(contact.frame_indices[-1])
    else:
        index = len(recording) - 1
    if 0 <= index < len(recording):
        frame, truth = recording.frame(index), recording.truth(index)
        cloud = fuse_frame(frame, rig)
        seg = choose_segmentation(recording, segmentation)
        labels_px = None if truth is None else truth.labels
        if seg == "truth" and labels_px is None:
            seg = "classical"
        labels = segment(cloud, seg, truth_pixel_labels=labels_px)
        keep = (labels == int(Label.OBJECT)) & cloud.thermal_valid
        scene.object_points_m = T.apply(cloud.xyz[keep])
        scene.object_temperature_c = cloud.temperature_c[keep].astype(np.float64)
        scene.frame_index = index
    if robot_path is not None:
        scene.waypoints_m = np.asarray(robot_path.positions_m, dtype=np.float64).copy()
        ok = np.ones(len(robot_path), dtype=bool)
        if report is not None:
            for f in report.failures:
                ok[f.index] = False
                scene.failures.setdefault(int(f.index), []).append(f"{f.check}: {f.detail}")
        scene.waypoint_ok = ok
    return scene


class EditModel:
    """The take the Edit and Run steps show: a :class:`TakeResult` (or None); psygnal ``changed()``."""

    changed = Signal()

    def __init__(self) -> None:
        self.result: TakeResult | None = None

    def set(self, result: TakeResult | None) -> None:
        self.result = result
        self.changed.emit()

    def failing_waypoints(self) -> list[tuple[int, str]]:
        """(waypoint, "check: detail; ...") of every failing waypoint, in path order."""
        if self.result is None:
            return []
        return [(i, "; ".join(r)) for i, r in sorted(self.result.scene.failures.items())]


def restore_take(session: TeachSession) -> TakeResult:
    """The :class:`TakeResult` of an opened session (its saved paths; the scene rebuilt from its recording).

    Raises RecordingError when the session has no readable recording.
    """
    rec = session.open_recording()
    contact, robot_path, report = session.contact_path, session.robot_path, session.check_report
    problem = None
    if robot_path is None:
        problem = (
            "the session has no robot path" if contact is not None else "the session has no contact path"
        )
    scene = edit_scene(rec, contact, robot_path, report)
    return TakeResult(contact, robot_path, report, scene, problem)
