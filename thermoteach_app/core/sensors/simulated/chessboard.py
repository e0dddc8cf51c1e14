"""Simulated views of the heated, lit-from-inside copper-plastic chessboard.

Each sensor's image is rendered analytically: every pixel's ray (``CameraModel.pixel_rays``,
distortion included) is intersected with the board plane; the board coordinates of the
intersection and their Jacobian with respect to the pixel give ``supersample x supersample``
sub-pixel samples per pixel, so edges are antialiased and corners are sub-pixel exact.

Physics (see ``notes/method.md``): the plastic squares (emissivity 0.92) are heated with a slow
gradient across the board; copper (emissivity 0.1) has the same temperature but mostly reflects
the room, so it looks cold. The apparent temperature is ``e T + (1 - e) T_reflected``. The
thermal image is then blurred (optics), gets NETD noise and is quantized like a FLIR A35 in
TemperatureLinear mode. The RGB camera and the 3D sensor's camera see the board lit from
inside: plastic bright, copper dark and coppery.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from thermoteach_app.core.calibration.board import ChessboardModel
from thermoteach_app.core.frames import Rig
from thermoteach_app.core.geometry import CameraModel, Transform

BOARD = "board"
FLANGE = "flange"


@dataclass(frozen=True)
class BoardAppearance:
    """How the board and the room look to the three sensors.

    Attributes
    ----------
    plastic_min_c, plastic_max_c:
        True plastic temperature at the board's cold and warm side (slow heating gradient
        along the board's x axis). Default 35 to 45 C: a heated board a few minutes after
        switching the heater on.
    room_c:
        Room temperature, also the temperature the copper reflects. Default 22 C.
    emissivity_plastic, emissivity_copper:
        0.92 (plastic) and 0.10 (bare copper), from the method notes.
    thermal_blur_px:
        Standard deviation of the thermal optics' blur in pixels. Default 0.6 px.
    netd_k:
        Temporal noise of the thermal camera (NETD). Default 0.05 K (FLIR A35 "below 50 mK").
    thermal_step_k:
        Quantization of the radiometric output: 0.04 K per count (TemperatureLinear).
    rgb_noise:
        Standard deviation of the RGB and intensity image noise in grey values. Default 2.
    depth_noise_m:
        Depth noise of the 3D sensor. Default 0.15 mm (sub-millimetre GOBO-type sensor).
    panel_falloff:
        The light panel behind the plastic is this much dimmer at the board's left and right
        edges than in its middle (RGB). Default 0.15. Uneven lighting pulls the detected RGB
        corners inwards (scale bias -6e-4 measured; -3e-4 with 0.05).
    supersample:
        Sub-samples per pixel edge. Default 4 (16 per pixel): coverage steps of 1/16 keep the
        corner bias far below the 0.05 px the calibration needs.
    """

    plastic_min_c: float = 38.0
    plastic_max_c: float = 42.0
    room_c: float = 22.0
    emissivity_plastic: float = 0.92
    emissivity_copper: float = 0.10
    thermal_blur_px: float = 0.6
    netd_k: float = 0.05
    thermal_step_k: float = 0.04
    rgb_noise: float = 2.0
    panel_falloff: float = 0.15
    depth_noise_m: float = 0.00015
    supersample: int = 4


@dataclass
class ChessboardView:
    """One simulated capture of the board by all three sensors.

    Attributes
    ----------
    T_sensor_board:
        True pose of the board in the 3D sensor's frame.
    rgb:
        (H, W, 3) uint8 colour image (RGB order) of the RGB camera.
    thermal_c:
        (H, W) float32 apparent temperature in degrees Celsius.
    intensity:
        (H, W) uint8 grey image of the 3D sensor's camera (same pixels as ``depth_m``).
    depth_m:
        (H, W) float32 z-depth in metres in the sensor frame, NaN off the board.
    T_base_flange:
        Robot flange pose for hand-eye views (board on the flange), else None.
    """

    T_sensor_board: Transform
    rgb: NDArray[np.uint8]
    thermal_c: NDArray[np.float32]
    intensity: NDArray[np.uint8]
    depth_m: NDArray[np.float32]
    T_base_flange: Transform | None = None


@dataclass(frozen=True)
class PoseSampling:
    """Random but plausible board poses.

    Attributes
    ----------
    distance_m:
        Range of the board centre's distance from the thermal camera. Default 0.65 to 1.15 m
        (the brief's 0.6 to 1.2 m, less a margin so the whole board fits the thermal image).
    max_tilt_deg:
        Largest angle between the board normal and the viewing direction. Default 40 degrees.
    max_roll_deg:
        In-plane rotation. Default 15 degrees.
    margin_px:
        The board's outline must stay this far inside every image. Default 3 px.
    """

    distance_m: tuple[float, float] = (0.65, 1.15)
    max_tilt_deg: float = 40.0
    max_roll_deg: float = 15.0
    margin_px: float = 3.0


@lru_cache(maxsize=8)
def _rays(camera: CameraModel) -> NDArray[np.float64]:
    """Cached ``camera.pixel_rays()`` (H, W, 3): undistorting every pixel is the costly part."""
    rays = camera.pixel_rays()
    rays.setflags(write=False)
    return rays


def _rot(axis: int, angle: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def board_inside(
    camera: CameraModel, T_cam_board: Transform, board: ChessboardModel, margin_px: float
) -> bool:
    """True when the board's whole outline projects inside ``camera``'s image, in front of it."""
    edge = np.linspace(0.0, 1.0, 9)[:, None]
    o = board.outline_m()
    pts = np.concatenate([o[k] + edge * (o[(k + 1) % 4] - o[k]) for k in range(4)])
    uv, z = camera.project(T_cam_board.apply(pts))
    if np.any(z <= 0.05) or not np.all(np.isfinite(uv)):
        return False
    inside_u = (uv[:, 0] >= margin_px) & (uv[:, 0] <= camera.width - 1 - margin_px)
    inside_v = (uv[:, 1] >= margin_px) & (uv[:, 1] <= camera.height - 1 - margin_px)
    return bool(np.all(inside_u & inside_v))


def sample_board_poses(
    rig: Rig, board: ChessboardModel, n: int, seed: int = 0, sampling: PoseSampling | None = None
) -> list[Transform]:
    """``n`` board poses ``T_sensor_board`` that all three sensors see whole (deterministic in ``seed``).

    The board centre is put at a uniformly random pixel of the thermal image (the narrowest
    camera) at a random distance, tilted and rolled at random, so the views cover the image.
    """
    sampling = sampling or PoseSampling()
    rng = np.random.default_rng(seed)
    cam = rig.thermal_camera
    cams = [(rig.thermal_camera, rig.T_thermal_sensor), (rig.rgb_camera, rig.T_rgb_sensor)]
    cams.append((rig.depth_camera, Transform.identity("sensor", "sensor")))
    poses: list[Transform] = []
    for _ in range(200 * n):
        if len(poses) == n:
            break
        d = rng.uniform(*sampling.distance_m)
        u, v = rng.uniform(0, cam.width - 1), rng.uniform(0, cam.height - 1)
        ray = _rays(cam)[int(v), int(u)]
        centre_thermal = ray / np.linalg.norm(ray) * d
        centre_sensor = rig.T_sensor_thermal.apply(centre_thermal[None])[0]
        tilt = np.deg2rad(sampling.max_tilt_deg) * np.sqrt(rng.uniform())
        azimuth = rng.uniform(0, 2 * np.pi)
        tilt_axis = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
        from scipy.spatial.transform import Rotation

        r_tilt = Rotation.from_rotvec(tilt_axis * tilt).as_matrix()
        r_roll = _rot(2, np.deg2rad(rng.uniform(-sampling.max_roll_deg, sampling.max_roll_deg)))
        # The board faces the thermal camera's viewing ray, then tilts away from it.
        r_face = rig.T_sensor_thermal.rotation
        r = r_face @ r_tilt @ r_roll
        t = centre_sensor - r @ board.center_m
        pose = Transform.from_rt(r, t, BOARD, "sensor")
        if all(board_inside(c, T_c_s @ pose, board, sampling.margin_px) for c, T_c_s in cams):
            poses.append(pose)
    if len(poses) < n:
        raise ValueError(f"could not place {n} boards inside all three images; got {len(poses)}")
    return poses


def _board_plane(camera: CameraModel, T_cam_board: Transform) -> tuple[NDArray, NDArray, NDArray]:
    """Board coordinates x, y (H, W) m of every pixel centre's ray-plane hit, and its z-depth (H, W) m."""
    rays = _rays(camera)
    r, t = T_cam_board.rotation, T_cam_board.translation
    n = r[:, 2]
    denom = rays @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(np.abs(denom) > 1e-12, (n @ t) / denom, np.nan)
    lam = np.where(lam > 0, lam, np.nan)
    p = rays * lam[..., None] - t
    return p @ r[:, 0], p @ r[:, 1], lam


def _fractions(
    board: ChessboardModel, camera: CameraModel, T_cam_board: Transform, ss: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per pixel (H, W): area fraction of plastic and of copper, the centre's board x (m) and depth (m).

    Sub-samples come from the pixel centre's board coordinates plus the Jacobian d(x, y)/d(u, v)
    (central differences of neighbouring centres, whose rays are exact); only the pixels near
    the board are supersampled.
    """
    x, y, depth = _board_plane(camera, T_cam_board)
    f_p = np.zeros(x.shape)
    f_c = np.zeros(x.shape)
    dxu, dxv = np.gradient(x, axis=1), np.gradient(x, axis=0)
    dyu, dyv = np.gradient(y, axis=1), np.gradient(y, axis=0)
    reach = 2.0 * (np.abs(dxu) + np.abs(dxv) + np.abs(dyu) + np.abs(dyv))
    x0, x1, y0, y1 = board.extent_m
    with np.errstate(invalid="ignore"):
        near = (x > x0 - reach) & (x < x1 + reach) & (y > y0 - reach) & (y < y1 + reach)
    rows, cols = np.nonzero(near)
    if rows.size:
        win = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
        off = (np.arange(ss) + 0.5) / ss - 0.5
        du, dv = (a.ravel() for a in np.meshgrid(off, off))
        xs = x[win][..., None] + dxu[win][..., None] * du + dxv[win][..., None] * dv
        ys = y[win][..., None] + dyu[win][..., None] * du + dyv[win][..., None] * dv
        good = np.isfinite(xs) & np.isfinite(ys)
        mat = board.material(np.where(good, xs, 1e9), np.where(good, ys, 1e9))
        f_p[win] = np.mean(mat == 1, axis=-1)
        f_c[win] = np.mean(mat == 2, axis=-1)
    return f_p, f_c, np.nan_to_num(x), depth


def render_thermal(
    camera: CameraModel,
    T_cam_board: Transform,
    board: ChessboardModel,
    rng: np.random.Generator,
    look: BoardAppearance | None = None,
) -> NDArray[np.float32]:
    """Radiometric image (H, W) float32, degrees Celsius, of the heated board."""
    look = look or BoardAppearance()
    f_p, f_c, x_b, _ = _fractions(board, camera, T_cam_board, look.supersample)
    x0, x1, _, _ = board.extent_m
    frac = np.clip((x_b - x0) / (x1 - x0), 0.0, 1.0)
    t_true = look.plastic_min_c + (look.plastic_max_c - look.plastic_min_c) * frac
    ep, ec, room = look.emissivity_plastic, look.emissivity_copper, look.room_c
    app_p = ep * t_true + (1 - ep) * room
    app_c = ec * t_true + (1 - ec) * room
    f_bg = np.clip(1.0 - f_p - f_c, 0.0, 1.0)
    vv = np.linspace(-1.0, 1.0, camera.height)[:, None]
    background = room + 0.3 * vv
    img = f_p * app_p + f_c * app_c + f_bg * background
    img = gaussian_filter(img, look.thermal_blur_px) if look.thermal_blur_px > 0 else img
    img = img + rng.normal(0.0, look.netd_k, img.shape)
    img = np.round(img / look.thermal_step_k) * look.thermal_step_k
    return img.astype(np.float32)


def _shading(camera: CameraModel) -> NDArray[np.float64]:
    """Vignetting cos^4 of the off-axis angle (H, W)."""
    rays = _rays(camera)
    cos = 1.0 / np.linalg.norm(rays, axis=-1)
    return cos**4


def render_rgb(
    camera: CameraModel,
    T_cam_board: Transform,
    board: ChessboardModel,
    rng: np.random.Generator,
    look: BoardAppearance | None = None,
) -> NDArray[np.uint8]:
    """Colour image (H, W, 3) uint8, RGB order, of the board lit from inside."""
    look = look or BoardAppearance()
    f_p, f_c, x_b, _ = _fractions(board, camera, T_cam_board, look.supersample)
    # The light panel behind the plastic is brightest in the middle; copper reflects a dim room,
    # more of it the more the board faces the camera.
    xc = board.center_m[0]
    half = max(board.extent_m[1] - xc, 1e-6)
    panel = 1.0 - look.panel_falloff * np.clip(np.abs(x_b - xc) / half, 0.0, 1.0) ** 2
    facing = float(abs(T_cam_board.rotation[2, 2]))
    plastic = np.array([235.0, 232.0, 220.0])
    copper = np.array([150.0, 90.0, 50.0]) * (0.4 + 0.3 * facing)
    room = np.array([55.0, 58.0, 62.0])
    f_bg = np.clip(1.0 - f_p - f_c, 0.0, 1.0)
    img = (f_p * panel)[..., None] * plastic + f_c[..., None] * copper + f_bg[..., None] * room
    img = img * _shading(camera)[..., None]
    img = img + rng.normal(0.0, look.rgb_noise, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def render_depth(
    camera: CameraModel,
    T_cam_board: Transform,
    board: ChessboardModel,
    rng: np.random.Generator,
    look: BoardAppearance | None = None,
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """The 3D sensor's depth (H, W) float32 m (NaN off the board) and intensity (H, W) uint8."""
    look = look or BoardAppearance()
    f_p, f_c, _, depth = _fractions(board, camera, T_cam_board, look.supersample)
    on = (f_p + f_c) > 0.999
    d = np.where(on, depth + rng.normal(0.0, look.depth_noise_m, depth.shape), np.nan)
    f_bg = np.clip(1.0 - f_p - f_c, 0.0, 1.0)
    grey = (f_p * 210.0 + f_c * 70.0 + f_bg * 35.0) * _shading(camera)
    grey = grey + rng.normal(0.0, look.rgb_noise, grey.shape)
    return d.astype(np.float32), np.clip(np.round(grey), 0, 255).astype(np.uint8)


def render_view(
    rig: Rig,
    board: ChessboardModel,
    T_sensor_board: Transform,
    rng: np.random.Generator,
    look: BoardAppearance | None = None,
    T_base_flange: Transform | None = None,
) -> ChessboardView:
    """Render one view of the board at ``T_sensor_board`` by the RGB, thermal and 3D sensors."""
    look = look or BoardAppearance()
    rgb = render_rgb(rig.rgb_camera, rig.T_rgb_sensor @ T_sensor_board, board, rng, look)
    thermal = render_thermal(rig.thermal_camera, rig.T_thermal_sensor @ T_sensor_board, board, rng, look)
    depth, intensity = render_depth(rig.depth_camera, T_sensor_board, board, rng, look)
    return ChessboardView(T_sensor_board, rgb, thermal, intensity, depth, T_base_flange)


def simulate_views(
    rig: Rig,
    board: ChessboardModel,
    n_views: int,
    seed: int = 0,
    look: BoardAppearance | None = None,
    sampling: PoseSampling | None = None,
) -> list[ChessboardView]:
    """``n_views`` views of the board held by hand at random plausible poses (deterministic in ``seed``)."""
    poses = sample_board_poses(rig, board, n_views, seed, sampling)
    rng = np.random.default_rng(seed + 1)
    return [render_view(rig, board, p, rng, look) for p in poses]


@dataclass(frozen=True)
class TouchPoint:
    """The robot's TCP on board corner ``corner`` (row-major index) of view ``view``.

    ``p_base_m`` is the TCP position the robot reports (base frame, m, with touch noise);
    ``p_sensor_true_m`` the corner's true position in the sensor frame (for tests).
    """

    view: int
    corner: int
    p_base_m: tuple[float, float, float]
    p_sensor_true_m: tuple[float, float, float]


def simulate_touch_points(
    rig: Rig,
    board: ChessboardModel,
    views: list[ChessboardView],
    noise_m: float = 0.0001,
    seed: int = 0,
) -> list[TouchPoint]:
    """The TCP touches the four outer inner corners of every view's board (0.1 mm noise by default)."""
    rng = np.random.default_rng(seed)
    obj = board.object_points()
    ids = [0, board.cols - 1, board.n_corners - board.cols, board.n_corners - 1]
    out = []
    for k, v in enumerate(views):
        p_sensor = v.T_sensor_board.apply(obj[ids])
        p_base = rig.T_base_sensor.apply(p_sensor) + rng.normal(0.0, noise_m, (len(ids), 3))
        for c, pb, ps in zip(ids, p_base, p_sensor, strict=True):
            out.append(TouchPoint(k, c, tuple(map(float, pb)), tuple(map(float, ps))))
    return out


@dataclass
class HandEyeSimulation:
    """Board on the flange: the true ``T_flange_board`` and the rendered views with their flange poses."""

    T_flange_board: Transform
    views: list[ChessboardView] = field(default_factory=list)


def default_flange_board() -> Transform:
    """True mount of the board on the flange: 8 cm out along the tool axis, turned 30 degrees."""
    r = _rot(2, np.deg2rad(30.0)) @ _rot(0, np.deg2rad(180.0))
    return Transform.from_rt(r, [0.01, -0.02, 0.08], BOARD, FLANGE)


def simulate_hand_eye(
    rig: Rig,
    board: ChessboardModel,
    n_views: int,
    seed: int = 0,
    T_flange_board: Transform | None = None,
    look: BoardAppearance | None = None,
) -> HandEyeSimulation:
    """Views of the board carried by the robot, with flange poses ``T_base_flange`` from the true rig.

    ``T_base_flange = T_base_sensor @ T_sensor_board @ T_flange_board^-1``: the robot moves the
    board to plausible poses in front of the sensors.
    """
    t_fb = T_flange_board or default_flange_board()
    poses = sample_board_poses(rig, board, n_views, seed)
    rng = np.random.default_rng(seed + 1)
    views = []
    for p in poses:
        t_bf = rig.T_base_sensor @ p @ t_fb.inverse()
        views.append(render_view(rig, board, p, rng, look, T_base_flange=t_bf))
    return HandEyeSimulation(t_fb, views)
