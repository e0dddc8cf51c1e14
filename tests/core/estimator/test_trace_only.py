"""The contact path from the heat trace alone (trace_only.py), on an analytic scene.

A plate seen by a static 3D sensor as a pixel grid; the finger slides along +x, hidden the whole
time (the 3D sensor sees no fingertip); a hand covers a disc around the finger and a palm
trailing behind it; the trace behind it cools with its age. Added to it, the two things that
look like fresh heat and are not: object pixels at the hand's silhouette in the thermal image
taking some of the skin's temperature (a crescent moving with the hand, and a patch under a
forearm that stays still to the end), and skin labelled object (points 30 cm in front of the
plate at 33 C).
"""

from __future__ import annotations

import numpy as np

from thermoteach_app.core.estimator.trace_only import TraceAccumulator, TraceConfig

Z0 = 0.8  # plate distance from the sensor, m
SPACING = 0.001  # pixel pitch on the plate, m
N_SIDE = 121  # pixels per side: a 12 cm square
X0, X1 = -0.045, 0.045  # the stroke, m (y = 0.003)
Y_TRACK = 0.003
SPEED = 0.03  # m/s
RATE = 10.0  # frames per second


def _grid():
    u = (np.arange(N_SIDE) - N_SIDE // 2) * SPACING
    x, y = np.meshgrid(u, u, indexing="xy")
    pts = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, Z0)])
    return pts, np.arange(x.size, dtype=np.int64)


def _frames(seed: int = 4):
    rng = np.random.default_rng(seed)
    pts, pix = _grid()
    touch_t, lift_t = 1.0, 1.0 + (X1 - X0) / SPEED
    n = int((lift_t + 2.0) * RATE)
    for i in range(n):
        t = i / RATE
        fx = X0 + SPEED * np.clip(t - touch_t, 0.0, lift_t - touch_t)
        touching = touch_t <= t <= lift_t
        # the trace: heated where the finger passed, cooling with the age since it passed
        passed = (pts[:, 0] <= fx) & (pts[:, 0] >= X0) & (t >= touch_t)
        age = np.where(passed, (fx - pts[:, 0]) / SPEED + max(t - lift_t, 0.0), np.inf)
        amp = 7.0 * np.sqrt(0.4 / (age + 0.4))
        temp = 22.0 + np.where(passed, amp * np.exp(-((pts[:, 1] - Y_TRACK) ** 2) / (2 * 0.004**2)), 0.0)
        temp += rng.normal(0.0, 0.05, len(temp))
        # the hand: over the plate from the touch to the end (lifted after the stroke); it
        # hides a disc around the finger and, while sliding, a palm trailing 20 mm behind it
        hand_on = t >= touch_t
        dx, dy = pts[:, 0] - fx, pts[:, 1] - Y_TRACK
        covered = hand_on & (np.hypot(dx, dy) < 0.012)
        if touching:
            covered |= (dx < 0) & (dx > -0.032) & (np.abs(dy) < 0.01)
        # its silhouette's fringe in the thermal image: a crescent 2 mm wide beside the hand
        # (the thermal camera looks from the side), warm while the hand is there
        ring = hand_on & ~covered & (np.hypot(dx, dy) < 0.014) & (dy < -0.004)
        temp = np.where(ring, temp + 6.0, temp)
        # a forearm held still over the plate's corner from 2 s on: its fringe stays warm
        corner = (t >= 2.0) & (pts[:, 0] > 0.05) & (pts[:, 1] < -0.05)
        temp = np.where(corner, 30.0, temp)
        keep = ~covered
        if hand_on:
            # skin the segmentation called object: 30 points 30 cm in front of the plate at
            # 33 C, each hiding the plate pixel behind it
            skin = np.column_stack(
                [rng.uniform(-0.01, 0.01, (30, 2)) + [fx - 0.03, 0.0], np.full(30, Z0 - 0.3)]
            )
            on_plate = skin[:, :2] * Z0 / (Z0 - 0.3)
            col = np.rint(on_plate[:, 0] / SPACING).astype(int) + N_SIDE // 2
            row = np.rint(on_plate[:, 1] / SPACING).astype(int) + N_SIDE // 2
            skin_pix = row * N_SIDE + col
            keep[skin_pix] = False
        obj, tc, px = pts[keep], temp[keep], pix[keep]
        if hand_on:
            obj = np.vstack([obj, skin])
            tc = np.concatenate([tc, np.full(30, 33.0)])
            px = np.concatenate([px, skin_pix])
        yield i, t, obj, tc, px, pix[covered], fx if touching else None


def _run(config: TraceConfig | None = None):
    acc = TraceAccumulator(N_SIDE, N_SIDE, config)
    truth = {}
    for i, t, obj, temp, pix, hand_pix, fx in _frames():
        acc.update(i, t, obj, temp, pix, hand_pix)
        truth[i] = fx
    return acc, truth


def test_the_hidden_stroke_is_read_from_its_trace():
    acc, _ = _run()
    pts = acc.contact_points()
    # the trace shows as the 32 mm palm slides off it: a point per frame (3 mm) from the start;
    # at the lift the palm uncovers its last 32 mm at once (one point), and the last 12 mm stay
    # under the hand (and its 6-pixel margin) to the end
    assert len(pts) >= 15
    pos = np.array([p[2] for p in pts])
    # on the track: across it within 0.5 mm, on the plate, inside the stroke's extent
    assert np.all(np.abs(pos[:, 1] - Y_TRACK) < 0.0005), np.round((pos[:, 1] - Y_TRACK) * 1e3, 2)
    assert np.all(np.abs(pos[:, 2] - Z0) < 0.0005)
    assert pos[:, 0].min() > X0 - 0.003 and pos[:, 0].max() < X1 + 0.003
    # it covers the stroke from its start to where the hand stayed, in order (the first heat
    # moves on with the finger)
    assert abs(pos[0, 0] - X0) < 0.003 and pos[-1, 0] > X1 - 0.032
    assert np.all(np.diff(pos[:, 0]) > -0.002)
    # normals: the plate's, facing the sensor
    normals = np.array([p[3] for p in pts])
    assert np.allclose(normals, [0.0, 0.0, -1.0], atol=0.05)
    times = [p[1] for p in pts]
    assert times == sorted(times)
    # reading the object right at the hand's silhouette, where the lingering hand's fringe
    # warms it, puts the last points millimetres off the track
    near, _ = _run(TraceConfig(hand_margin_px=0))
    off = np.abs(np.array([p[2][1] for p in near.contact_points()]) - Y_TRACK)
    assert off.max() > 0.002


def test_skin_and_the_silhouette_fringe_are_not_fresh_heat():
    acc, _ = _run()
    kept = np.flatnonzero(acc._kept())
    xyz = acc.xyz_m[kept]
    # nothing kept in front of the plate, nor under the still forearm's corner
    assert np.all(np.abs(xyz[:, 2] - Z0) < 0.001)
    assert not np.any((xyz[:, 0] > 0.05) & (xyz[:, 1] < -0.05))
    # without the cooling test the forearm's corner passes for a trace
    loose, _ = _run(TraceConfig(cooled_fraction=1.0))
    k2 = np.flatnonzero(loose._kept())
    assert np.any((loose.xyz_m[k2, 0] > 0.05) & (loose.xyz_m[k2, 1] < -0.05))


def test_a_warm_object_without_a_touch_gives_no_trace():
    # the object 8 K above the room all along: no rise over its own temperature, no point
    acc = TraceAccumulator(N_SIDE, N_SIDE)
    pts, pix = _grid()
    rng = np.random.default_rng(1)
    for i in range(30):
        acc.update(i, i / RATE, pts, 30.0 + rng.normal(0.0, 0.05, len(pts)), pix)
    assert acc.n_fresh() == 0 and acc.contact_points() == []
