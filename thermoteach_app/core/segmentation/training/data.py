"""Training data for the network segmentation, rendered by the simulated cell.

Each scene seed draws one :class:`SimulationConfig` with wide variation (:func:`scene_config`),
renders a few frames of it at random times (heat traces of every age, hovering and touching),
fuses them and keeps, per frame, the two point sets the network sees at inference
(:mod:`thermoteach_app.core.segmentation.network.inference`): the whole cloud at the coarse
voxel size and the box around the (true) hand at the fine one, with the simulator's labels.
Training and validation are split by scene seed.

The simulator's defaults are not touched: every variation is a field of ``SimulationConfig``.
A glove is a hand with a glove's colour and a cooler surface (27-30 C); the simulator has no
sleeve.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.frames import FusedCloud, Label
from thermoteach_app.core.segmentation.network.inference import InferenceConfig
from thermoteach_app.core.segmentation.network.sampling import box_mask, voxel_sample
from thermoteach_app.core.segmentation.truth import truth_labels
from thermoteach_app.core.sensors.simulated.config import SimulationConfig

#: Light to dark skin tones (RGB 0..1) around the simulator's default (0.87, 0.67, 0.55).
SKIN_TONES = (
    (0.95, 0.78, 0.68),
    (0.87, 0.67, 0.55),
    (0.78, 0.57, 0.44),
    (0.62, 0.43, 0.31),
    (0.45, 0.30, 0.21),
    (0.30, 0.20, 0.14),
)
#: Glove colours: blue nitrile, black, white cotton, grey.
GLOVE_COLOURS = ((0.25, 0.40, 0.85), (0.08, 0.08, 0.09), (0.92, 0.92, 0.90), (0.55, 0.56, 0.58))
#: Objects coloured like skin (raw wood, beige, pink plastic).
SKIN_LIKE_OBJECTS = ((0.82, 0.64, 0.50), (0.90, 0.72, 0.58), (0.70, 0.52, 0.38), (0.93, 0.70, 0.62))
RESOLUTIONS = (0.25, 0.35, 0.5, 0.5, 0.75, 1.0)
#: Scene seeds from here on are never drawn for training or validation (tests and benchmarks).
HELD_OUT_SEED_START = 1_000_000


def scene_config(seed: int, **overrides: Any) -> SimulationConfig:
    """A randomly varied simulated scene (see the module docstring); ``overrides`` fix fields."""
    rng = np.random.default_rng([seed, 12])
    ambient = float(rng.uniform(18.0, 28.0))
    glove = rng.random() < 0.15
    u = rng.random()
    object_c = ambient + (
        float(rng.uniform(6.0, 10.0)) if u < 0.2 else float(rng.uniform(-6.0, -3.0)) if u < 0.3 else 0.0
    )
    object_rgb = None
    v = rng.random()
    if v < 0.3:
        object_rgb = SKIN_LIKE_OBJECTS[rng.integers(len(SKIN_LIKE_OBJECTS))]
    elif v < 0.5:
        object_rgb = tuple(float(c) for c in rng.uniform(0.05, 0.95, 3))
    finger = float(rng.uniform(0.012, 0.022))
    scale = float(RESOLUTIONS[rng.integers(len(RESOLUTIONS))])
    kw: dict[str, Any] = {
        "seed": int(seed),
        "object": ("plate", "cylinder", "freeform")[rng.integers(3)],
        "stroke": ("line", "arc", "zigzag")[rng.integers(3)],
        "material": ("abs", "pla", "wood", "aluminium")[rng.integers(4)],
        "ambient_c": ambient,
        "object_c": object_c,
        "skin_c": float(rng.uniform(27.0, 30.0)) if glove else float(rng.uniform(31.0, 35.0)),
        "skin_rgb": GLOVE_COLOURS[rng.integers(len(GLOVE_COLOURS))]
        if glove
        else SKIN_TONES[rng.integers(len(SKIN_TONES))],
        "object_rgb": object_rgb,
        "finger_width_m": finger,
        "contact_radius_m": min(0.005, 0.4 * finger),
        "palm_scale": float(rng.uniform(0.8, 1.25)),
        "hand_lean": ("fixed", "along", "against", "left", "right")[rng.integers(5)],
        "hand_azimuth_deg": float(rng.uniform(-80.0, 20.0)),
        "finger_pitch_deg": float(rng.uniform(30.0, 60.0)),
        "hover_height_m": float(rng.uniform(0.005, 0.04)),
        "sensor_view_angle_deg": float(rng.uniform(15.0, 65.0)),
        "sensor_azimuth_deg": float(rng.uniform(-120.0, -60.0)),
        "sensor_distance_m": float(rng.uniform(0.8, 1.3)),
        "depth_scale": scale,
        "rgb_scale": scale,
        "depth_dropout": float(rng.uniform(0.0, 0.01)),
        "depth_edge_holes_px": int(rng.integers(0, 3)),
        "render_whole_forearm": bool(rng.random() < 0.5),
        "length_m": float(rng.uniform(0.08, 0.15)),
        "tail_s": 1.0,
    }
    kw.update(overrides)
    return SimulationConfig(**kw)


@dataclass
class PointSet:
    """One point set the network is trained on: arrays of a :class:`FusedCloud` plus labels.

    ``kind`` is ``"coarse"`` (the whole cloud) or ``"roi"`` (the box around the hand);
    ``ambient_c`` is the whole cloud's ambient estimate.
    """

    xyz: NDArray[np.float32]
    rgb: NDArray[np.uint8]
    temperature_c: NDArray[np.float32]
    rgb_valid: NDArray[np.bool_]
    thermal_valid: NDArray[np.bool_]
    labels: NDArray[np.int8]
    ambient_c: float
    kind: str
    seed: int

    def cloud(self, index: NDArray[np.int64] | None = None) -> FusedCloud:
        s = slice(None) if index is None else index
        n = len(self.xyz[s])
        return FusedCloud(
            xyz=self.xyz[s].astype(np.float64),
            rgb=self.rgb[s],
            temperature_c=self.temperature_c[s],
            rgb_valid=self.rgb_valid[s],
            thermal_valid=self.thermal_valid[s],
            pixel_index=np.arange(n, dtype=np.int64),
        )


def point_sets(
    cloud: FusedCloud,
    labels: NDArray[np.int8],
    inference: InferenceConfig,
    rng: np.random.Generator,
    seed: int,
) -> list[PointSet]:
    """The coarse and (where a hand is seen) the ROI point set of one labelled cloud.

    The voxel sizes and the ROI margin are jittered (x0.8 to x1.25; the margin x0.4 to x1.07,
    18 to 48 mm around the default 45 mm, the range the shipped weights were trained on) so
    that the network does not depend on their exact values. At inference the ROI box is grown around
    the hand the coarse pass found, and the coarse pass often calls a touching fingertip
    object: the box then ends close beyond the tip, which the ROI pass must still call hand
    (trained only on boxes around the whole true hand, it called the tip object in 6 of 40
    frames of a line). So half the ROI boxes are grown around the hand without its points
    within 5-25 mm (uniform) of the object.
    """
    from thermoteach_app.core.segmentation.network.features import ambient_estimate_c

    ambient = ambient_estimate_c(cloud)
    out = []

    def keep(idx: NDArray[np.int64], kind: str) -> None:
        out.append(
            PointSet(
                cloud.xyz[idx].astype(np.float32),
                cloud.rgb[idx],
                cloud.temperature_c[idx],
                cloud.rgb_valid[idx],
                cloud.thermal_valid[idx],
                labels[idx],
                ambient,
                kind,
                seed,
            )
        )

    coarse = voxel_sample(
        cloud.xyz, inference.coarse_voxel_m * rng.uniform(0.8, 1.25), inference.coarse_max_points, rng
    )
    keep(coarse.keep, "coarse")
    hand = labels == int(Label.HAND)
    if hand.sum() >= 20:
        around = cloud.xyz[hand]
        obj = labels == int(Label.OBJECT)
        if obj.any() and rng.random() < 0.5:
            from scipy.spatial import cKDTree

            gap, _ = cKDTree(cloud.xyz[obj]).query(around, distance_upper_bound=0.025)
            far = gap > rng.uniform(0.005, 0.025)
            if far.sum() >= 20:
                around = around[far]
        roi = np.flatnonzero(box_mask(cloud.xyz, around, inference.roi_margin_m * rng.uniform(0.4, 1.07)))
        fine = voxel_sample(
            cloud.xyz[roi], inference.roi_voxel_m * rng.uniform(0.8, 1.25), inference.roi_max_points, rng
        )
        keep(roi[fine.keep], "roi")
    return out


def touch_down_frames(cell: Any, before_s: float = 0.1, after_s: float = 0.5) -> NDArray[np.int64]:
    """Indices of ``cell``'s frames from ``before_s`` before to ``after_s`` after a touch-down.

    A touch-down is the start of each contact interval of the simulated stroke.
    """
    times = np.array([cell.frame_time_s(i) for i in range(cell.n_frames)])
    near = np.zeros(cell.n_frames, dtype=bool)
    for start, _end in cell.plan.contact_intervals():
        near |= (times >= start - before_s) & (times <= start + after_s)
    return np.flatnonzero(near)


def sample_frames(cell: Any, frames: int, rng: np.random.Generator) -> NDArray[np.int64]:
    """``frames`` distinct frame indices of ``cell``, sorted.

    One from the touch-down window (:func:`touch_down_frames`), the rest uniformly from the
    whole recording.
    """
    n = min(frames, cell.n_frames)
    if n <= 0:
        return np.zeros(0, dtype=np.int64)
    window = touch_down_frames(cell)
    chosen: list[int] = [int(rng.choice(window))] if len(window) else []
    rest = np.setdiff1d(np.arange(cell.n_frames), chosen)
    chosen += [int(i) for i in rng.choice(rest, size=n - len(chosen), replace=False)]
    return np.sort(np.array(chosen, dtype=np.int64))


def render_scene(
    seed: int, frames: int, inference: InferenceConfig, config: SimulationConfig | None = None
) -> list[PointSet]:
    """Point sets of ``frames`` frames of scene ``seed`` (``scene_config(seed)`` by default).

    One frame is drawn from the touch-down window (0.1 s before to 0.5 s after the
    finger reaches the surface, where no trace lies under the tip yet and the tip is
    geometrically continuous with the surface), the others at random times.
    """
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell

    cfg = config or scene_config(seed)
    cell = SimulatedCell(cfg)
    rng = np.random.default_rng([seed, 13])
    idx = sample_frames(cell, frames, rng)
    out: list[PointSet] = []
    for i in idx:
        frame, truth = cell.render_with_truth(int(i))
        cloud = fuse_frame(frame, cell.rig)
        assert truth.labels is not None
        out += point_sets(cloud, truth_labels(cloud, truth.labels), inference, rng, seed)
    return out


def render_scenes(
    seeds: Sequence[int],
    frames: int,
    inference: InferenceConfig,
    progress: Callable[[int, int], None] | None = None,
) -> list[PointSet]:
    """Point sets of several scenes (see :func:`render_scene`); ``progress(done, total)`` after each."""
    out: list[PointSet] = []
    for k, s in enumerate(seeds, start=1):
        out += render_scene(int(s), frames, inference)
        if progress is not None:
            progress(k, len(seeds))
    return out


_FIELDS = ("xyz", "rgb", "temperature_c", "rgb_valid", "thermal_valid", "labels")


def save_point_sets(path: str | Path, sets: Sequence[PointSet]) -> None:
    """Cache point sets in one ``.npz`` file."""
    arrays: dict[str, Any] = {}
    for i, s in enumerate(sets):
        for f in _FIELDS:
            arrays[f"{i}_{f}"] = getattr(s, f)
        arrays[f"{i}_meta"] = np.array([s.ambient_c, float(s.seed), 1.0 if s.kind == "roi" else 0.0])
    np.savez_compressed(path, n=np.array(len(sets)), **arrays)


def load_point_sets(path: str | Path) -> list[PointSet]:
    """Point sets cached by :func:`save_point_sets`."""
    with np.load(path) as z:
        out = []
        for i in range(int(z["n"])):
            a, seed, roi = z[f"{i}_meta"]
            out.append(
                PointSet(*(z[f"{i}_{f}"] for f in _FIELDS), float(a), "roi" if roi else "coarse", int(seed))
            )
    return out


def with_overrides(config: SimulationConfig, **kw: Any) -> SimulationConfig:
    """``config`` with some fields replaced (for the benchmark's hard cases)."""
    return replace(config, **kw)
