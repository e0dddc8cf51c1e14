"""A calibration made at one image resolution, used at another: scale the intrinsics.

Scaling an image by ``s`` (same field of view, same lens) scales the focal lengths by ``s`` and
moves the principal point with the pixel centres: ``c' = s (c + 0.5) - 0.5``; the distortion
coefficients act on normalized coordinates and do not change. Extrinsics do not change.
"""

from __future__ import annotations

from dataclasses import replace

from thermoteach_app.core.frames import Rig
from thermoteach_app.core.geometry import CameraModel

CAMERAS = ("depth_camera", "rgb_camera", "thermal_camera")


def scale_camera(camera: CameraModel, width: int, height: int) -> CameraModel:
    """``camera`` for images of ``width`` x ``height`` px (same field of view); raises if the aspect changes.

    >>> cam = CameraModel(640, 512, 800.0, 800.0, 319.5, 255.5)
    >>> scale_camera(cam, 1280, 1024).cx
    639.5
    """
    sx, sy = width / camera.width, height / camera.height
    if abs(sx - sy) > 0.01 * max(sx, sy):
        raise ValueError(
            f"camera {camera.name}: {camera.width}x{camera.height} to {width}x{height} changes the aspect ratio"
        )
    return replace(
        camera,
        width=int(width),
        height=int(height),
        fx=camera.fx * sx,
        fy=camera.fy * sy,
        cx=sx * (camera.cx + 0.5) - 0.5,
        cy=sy * (camera.cy + 0.5) - 0.5,
    )


def scale_rig(rig: Rig, sizes: dict[str, tuple[int, int]]) -> tuple[Rig, list[str]]:
    """``rig`` with each camera named in ``sizes`` (``"rgb_camera"``: (w, h) px) scaled to that size.

    Returns the rig and one line per camera it changed ("rgb_camera: intrinsics scaled from
    640x512 to 1280x1024 (x2)"), for the user to see.
    """
    changes, notes = {}, []
    for name, (w, h) in sizes.items():
        cam: CameraModel = getattr(rig, name)
        if (cam.width, cam.height) == (w, h):
            continue
        changes[name] = scale_camera(cam, w, h)
        notes.append(
            f"{name}: intrinsics scaled from {cam.width}x{cam.height} to {w}x{h} (x{w / cam.width:g})"
        )
    return replace(rig, **changes), notes


def size_ratio_hint(rig: Rig, sensor_rig: Rig) -> str:
    """What to do when ``rig``'s image sizes differ from ``sensor_rig``'s ("" when they match)."""
    ratios = []
    for name in CAMERAS:
        a, b = getattr(sensor_rig, name), getattr(rig, name)
        if (a.width, a.height) != (b.width, b.height):
            ratios.append((name, b.width / a.width))
    if not ratios:
        return ""
    names = ", ".join(n for n, _ in ratios)
    uniform = len({round(r, 4) for _, r in ratios}) == 1
    if uniform and {n for n, _ in ratios} <= {"depth_camera", "rgb_camera"}:
        return (
            f"the calibration's {names} are at {ratios[0][1]:g} of the sensor's resolution: record at its "
            f"resolution with --resolution-scale (times {ratios[0][1]:g}), or pass --scale-calibration to "
            "scale its intrinsics to the sensor's"
        )
    return (
        f"pass --scale-calibration to scale the calibration's {names} intrinsics to the sensor's image sizes"
    )
