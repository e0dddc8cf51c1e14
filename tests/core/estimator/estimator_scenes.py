"""Analytic scenes for the estimator tests: a flat object, a cylindrical finger, a heat trace.

The object is the plane z = Z0 of the sensor frame (facing the sensor, which looks along +z);
the finger is a cylinder of radius R_F whose axis is parallel to z, its tip ``gap`` in front of
the plane. Object points under the finger are hidden (the sensor cannot see through it).
"""

from __future__ import annotations

import numpy as np

Z0 = 1.0
R_F = 0.008


def plane_points(
    half_m: float, spacing_m: float, *, jitter_m: float = 0.0, seed: int = 0, z: float = Z0
) -> np.ndarray:
    """(N, 3) grid on the plane z, |x|, |y| <= half, with uniform in-plane jitter."""
    g = np.arange(-half_m, half_m + 1e-12, spacing_m)
    x, y = np.meshgrid(g, g, indexing="ij")
    p = np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]
    if jitter_m:
        rng = np.random.default_rng(seed)
        p[:, :2] += rng.uniform(-jitter_m, jitter_m, (len(p), 2))
    return p


def finger_points(
    center_xy, *, radius_m: float = R_F, gap_m: float = 0.0, length_m: float = 0.05, spacing_m: float = 0.0005
) -> np.ndarray:
    """(M, 3) surface of a finger cylinder (and its flat tip) standing on the plane at ``center_xy``."""
    cx, cy = center_xy
    n_around = int(np.ceil(2 * np.pi * radius_m / spacing_m))
    ang = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    zs = Z0 - gap_m - np.arange(0.0, length_m, spacing_m)
    a, zz = np.meshgrid(ang, zs, indexing="ij")
    side = np.c_[cx + radius_m * np.cos(a).ravel(), cy + radius_m * np.sin(a).ravel(), zz.ravel()]
    tip = plane_points(radius_m, spacing_m, z=Z0 - gap_m)
    tip = tip[np.hypot(tip[:, 0], tip[:, 1]) <= radius_m]
    tip[:, 0] += cx
    tip[:, 1] += cy
    return np.r_[side, tip]


def visible(points: np.ndarray, finger_xy, radius_m: float = R_F) -> np.ndarray:
    """The object points not hidden under the finger."""
    d = np.hypot(points[:, 0] - finger_xy[0], points[:, 1] - finger_xy[1])
    return points[d > radius_m]


def trace_temperature(
    points: np.ndarray,
    finger_x: float,
    *,
    speed: float = 0.03,
    sigma: float = 0.004,
    amp0: float = 7.0,
    dwell: float = 0.4,
    ambient: float = 22.0,
    bump=None,
) -> np.ndarray:
    """Temperature (C) of a straight trace along +x on y = 0, the finger now at ``finger_x``.

    The centre-line excess decays with the age tau = (finger_x - x) / speed as
    amp0 * sqrt(dwell / (tau + dwell)) (method notes); ahead of the finger it falls off as a
    Gaussian. ``bump(x)`` multiplies the amplitude (non-uniform pressure).
    """
    x, y = points[:, 0], points[:, 1]
    tau = np.maximum(finger_x - x, 0.0) / speed
    amp = amp0 * np.sqrt(dwell / (tau + dwell))
    amp = np.where(x > finger_x, amp0 * np.exp(-((x - finger_x) ** 2) / (2 * sigma**2)), amp)
    if bump is not None:
        amp = amp * bump(x)
    return ambient + amp * np.exp(-(y**2) / (2 * sigma**2))


def stroke_frames(
    *,
    n: int = 30,
    step_m: float = 0.003,
    x0: float = -0.04,
    spacing: float = 0.0007,
    noise_k: float = 0.0,
    seed: int = 0,
    bump=None,
    fps: float = 10.0,
):
    """Frames of a finger sliding along +x: (index, time, object points, temperatures, hand points)."""
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(n):
        fx = x0 + i * step_m
        obj = visible(plane_points(0.07, spacing, jitter_m=0.15 * spacing, seed=seed * 1000 + i), (fx, 0.0))
        t = trace_temperature(obj, fx, speed=step_m * fps, bump=bump)
        if noise_k:
            t = t + rng.normal(0.0, noise_k, len(t))
        frames.append((i, i / fps, obj, t, finger_points((fx, 0.0), spacing_m=0.001)))
    return frames
