"""The simulated calibration cell: a movable board, the three sensors, a UR for touch points.

The technician moves the board by keys or to the suggested pose; the simulated sensors render
it; the simulated UR's TCP is jogged onto board corners. For hand-eye registration the board
is mounted on the UR's flange (:meth:`SimulatedCalibrationCell.mount_on_flange`): then the
robot carries it, and every move of the board is a move of the flange.

Frames: the board pose is ``T_sensor_board`` (the 3D sensor's frame); moves are given in the
frame of the camera that guides the step (``"rgb"`` or ``"thermal"``): translations in metres
along its x (right), y (down), z (forward), rotations in degrees about its axes. The TCP is in
the robot base frame (metres).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.calibration.coverage import PoseSuggestion
from thermoteach_app.core.calibration.guided import board_rotation, pose_for_suggestion
from thermoteach_app.core.calibration.wizard import LiveFrame
from thermoteach_app.core.frames import RGB, THERMAL, Rig
from thermoteach_app.core.geometry import Transform


class SimulatedCalibrationCell:
    """A board in front of the simulated sensors and a simulated UR (touch points).

    Parameters
    ----------
    rig:
        The true rig the images are rendered with (:func:`default_rig`, scaled for speed).
    board:
        The board.
    seed:
        Seed of the sensor noise and of the touch noise.
    heated:
        False renders a cold board (no thermal contrast): the heating check says no-go.
    touch_noise_m:
        Standard deviation of the TCP's placement on a corner (m). Default 0.1 mm.
    """

    def __init__(
        self,
        rig: Rig,
        board: ChessboardModel,
        seed: int = 0,
        heated: bool = True,
        touch_noise_m: float = 0.0001,
    ) -> None:
        from thermoteach_app.core.sensors.simulated.chessboard import BoardAppearance

        self.rig = rig
        self.board = board
        # the sensors' noise, drawn per rendered frame, and the technician's hand, drawn per
        # action: apart, the poses do not depend on how many frames were shown in between
        self.rng = np.random.default_rng(seed)
        self.hand_rng = np.random.default_rng([seed, 1])
        self.touch_noise_m = touch_noise_m
        self.look = BoardAppearance()
        self.heated = heated
        #: the board's mount on the flange while it is mounted (hand-eye), else None
        self.T_flange_board: Transform | None = None
        self.T_sensor_board = self._facing(THERMAL, 1.0)
        self.tcp_base_m = self.rig.T_base_sensor.apply(np.array([[0.0, 0.2, 0.8]]))[0]

    # -- the board, free or on the flange ----------------------------------------------------------
    @property
    def T_sensor_board(self) -> Transform:  # noqa: N802
        """Where the board is (3D sensor frame)."""
        return self._T_sensor_board

    @T_sensor_board.setter
    def T_sensor_board(self, pose: Transform) -> None:  # noqa: N802
        # mounted, the flange follows the board (the robot is what moves it)
        self._T_sensor_board = Transform(pose.matrix, "board", "sensor")
        if self.T_flange_board is not None:
            self.tcp_base_m = self.T_base_flange.translation.copy()

    @property
    def T_base_flange(self) -> Transform:  # noqa: N802
        """The flange's pose in the base frame: where the board puts it while mounted."""
        if self.T_flange_board is None:
            raise ValueError("the board is not on the flange")
        t = self.rig.T_base_sensor @ self.T_sensor_board @ self.T_flange_board.inverse()
        return Transform(t.matrix, "flange", "base")

    def mount_on_flange(self, on: bool = True, stand_off_m: float = 0.08) -> None:
        """Mount the board on the flange (hand-eye) or take it off (it stays where it is).

        The mount: the board's centre ``stand_off_m`` along the flange's z, its face (board
        z) against the flange's z, turned 30 degrees about it and 5 mm off-centre, so that
        the registration has a mount to find that is not the identity.
        """
        if not on:
            self.T_flange_board = None
            return
        r = Rotation.from_euler("xz", [180.0, 30.0], degrees=True).as_matrix()
        centre_flange = np.array([0.005, -0.003, stand_off_m])
        self.T_flange_board = Transform.from_rt(r, centre_flange - r @ self.board.center_m, "board", "flange")
        self.T_sensor_board = self.T_sensor_board  # the flange moves to where the board is

    def next_flange_pose(self, max_tilt_deg: float = 30.0) -> bool:
        """Move the board (and so the flange) to a new random pose for hand-eye.

        Turned up to ``max_tilt_deg`` about both image axes and about the view, 0.85-1.15 m
        from the 3D sensor, wholly in its image. False when no pose fits (the board stays).
        """
        cam = self.rig.depth_camera
        r = self.hand_rng
        ident = Transform.identity("sensor", "sensor")
        for _ in range(20):
            s = PoseSuggestion(
                (cam.width * r.uniform(0.35, 0.65), cam.height * r.uniform(0.35, 0.65)),
                float(r.uniform(-max_tilt_deg, max_tilt_deg)),
                float(r.uniform(-max_tilt_deg, max_tilt_deg)),
                float(r.uniform(0.85, 1.15)),
                "",
            )
            pose = pose_for_suggestion(
                s, cam, ident, self.board, [(cam, ident)], r.uniform(-max_tilt_deg, max_tilt_deg)
            )
            if pose is not None:
                self.T_sensor_board = pose
                return True
        return False

    def read_pose(self) -> Transform:
        """The robot's pose (base frame).

        The flange while the board is mounted, else the TCP (the probe tip, oriented as the base).
        """
        if self.T_flange_board is not None:
            return self.T_base_flange
        return Transform.from_rt(np.eye(3), self.tcp_base_m, "flange", "base")

    @property
    def heated(self) -> bool:
        return self._heated

    @heated.setter
    def heated(self, on: bool) -> None:
        from dataclasses import replace

        self._heated = bool(on)
        room = self.look.room_c
        self._look = (
            self.look if on else replace(self.look, plastic_min_c=room + 0.2, plastic_max_c=room + 0.4)
        )

    def _cam(self, name: str) -> tuple:
        if name == RGB:
            return self.rig.rgb_camera, self.rig.T_sensor_rgb
        return self.rig.thermal_camera, self.rig.T_sensor_thermal

    def _facing(self, camera: str, distance_m: float) -> Transform:
        cam, t_sc = self._cam(camera)
        r = board_rotation(0.0, 0.0)
        t = np.array([0.0, 0.0, distance_m]) - r @ self.board.center_m
        return Transform((t_sc @ Transform.from_rt(r, t, "board", cam.name)).matrix, "board", "sensor")

    def move(self, camera: str, translation_m=(0.0, 0.0, 0.0), rotation_deg=(0.0, 0.0, 0.0)) -> None:
        """Move the board by a translation (m) and a rotation about its centre (degrees), in ``camera``'s frame."""
        cam, t_sc = self._cam(camera)
        t_cb = t_sc.inverse() @ self.T_sensor_board
        centre = t_cb.apply(self.board.center_m[None])[0]
        rot = Rotation.from_rotvec(np.radians(rotation_deg)).as_matrix()
        r_new = rot @ t_cb.rotation
        c_new = centre + np.asarray(translation_m, float)
        t_new = Transform.from_rt(r_new, c_new - r_new @ self.board.center_m, "board", cam.name)
        self.T_sensor_board = Transform((t_sc @ t_new).matrix, "board", "sensor")

    def go_to(self, suggestion: PoseSuggestion, camera: str, all_three: bool) -> bool:
        """Put the board where ``suggestion`` asks in ``camera``'s image; False if no pose fits the images."""
        cam, t_sc = self._cam(camera)
        must = [(cam, t_sc.inverse())]
        if all_three:
            must = [
                (self.rig.rgb_camera, self.rig.T_rgb_sensor),
                (self.rig.thermal_camera, self.rig.T_thermal_sensor),
                (self.rig.depth_camera, Transform.identity("sensor", "sensor")),
            ]
        # A hand misses by a couple of degrees and per cent (and a repeated suggestion gives a new view).
        r = self.hand_rng
        s = suggestion
        aimed = PoseSuggestion(
            (s.centre_px[0] + r.normal(0, 0.01 * cam.width), s.centre_px[1] + r.normal(0, 0.01 * cam.height)),
            s.tilt_lr_deg + r.normal(0, 2.0),
            s.tilt_ud_deg + r.normal(0, 2.0),
            s.distance_m * (1 + r.normal(0, 0.02)),
            s.text,
        )
        pose = pose_for_suggestion(aimed, cam, t_sc, self.board, must, r.uniform(-8, 8))
        if pose is None:
            return False
        self.T_sensor_board = pose
        return True

    def render(self, T_sensor_board: Transform | None = None) -> LiveFrame:  # noqa: N803
        """The three sensors' images of the board at ``T_sensor_board`` (default: where it is)."""
        from thermoteach_app.core.sensors.simulated.chessboard import render_view

        v = render_view(self.rig, self.board, T_sensor_board or self.T_sensor_board, self.rng, self._look)
        return LiveFrame(v.rgb, v.thermal_c, v.intensity, v.depth_m)

    # -- the simulated UR -------------------------------------------------------------------
    def corner_base_m(self, corner: int, T_sensor_board: Transform | None = None) -> NDArray[np.float64]:  # noqa: N803
        """True position of board corner ``corner`` in the base frame (m)."""
        pose = T_sensor_board or self.T_sensor_board
        return self.rig.T_base_sensor.apply(pose.apply(self.board.object_points()[[corner]]))[0]

    def jog(self, axis: int, step_m: float) -> None:
        """Move the TCP along base axis ``axis`` (0 x, 1 y, 2 z) by ``step_m`` metres.

        With the board mounted, the flange moves, and the board with it.
        """
        if self.T_flange_board is not None:
            d = np.zeros(3)
            d[axis] = step_m
            m = self.T_sensor_board.matrix.copy()
            m[:3, 3] += self.rig.T_base_sensor.inverse().apply_vectors(d[None])[0]
            self.T_sensor_board = Transform(m, "board", "sensor")
            return
        self.tcp_base_m = self.tcp_base_m.copy()
        self.tcp_base_m[axis] += step_m

    def tcp_to_corner(self, corner: int, T_sensor_board: Transform | None = None) -> None:  # noqa: N803
        """Jog the TCP onto a corner, as a technician would, within ``touch_noise_m``."""
        self.tcp_base_m = self.corner_base_m(corner, T_sensor_board) + self.hand_rng.normal(
            0, self.touch_noise_m, 3
        )

    def read_tcp(self) -> tuple[float, float, float]:
        """The TCP position the robot reports (base frame, m)."""
        return tuple(float(x) for x in self.tcp_base_m)  # type: ignore[return-value]

    # -- the rest of the TouchProbe protocol (core.calibration.touch_probe) -------------------
    @property
    def description(self) -> str:
        """What the simulated UR holds: the touch probe tip, or the board (hand-eye)."""
        return "simulated UR5e, " + (
            "the board on the flange" if self.T_flange_board is not None else "touch probe tip"
        )

    can_jog = True
    can_freedrive = False
    is_connected = True

    def connect(self) -> None:
        """The simulated UR is always connected."""

    def disconnect(self) -> None:
        """Nothing to close."""

    def set_freedrive(self, on: bool) -> None:
        from thermoteach_app.core.calibration.touch_probe import TouchProbeError

        raise TouchProbeError("the simulated UR is jogged with the buttons; it has no freedrive")

    def active_tcp(self) -> None:
        """The simulated UR's TCP is the probe tip by construction: nothing to compare."""
        return None
