import json

import numpy as np
import pytest
from estimator_scenes import (
    Z0,
    capsule_finger_points,
    plane_points,
    stroke_frames,
    trace_temperature,
    visible,
)

from thermoteach_app.cli import main
from thermoteach_app.core.contact_path import load_contact_path
from thermoteach_app.core.estimator.config import METHODS, EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator, cooling_rates
from thermoteach_app.core.estimator.source import contact_path_from_points, split_cloud, thin_contact_path
from thermoteach_app.core.evaluation import evaluate_points


def run(frames, cfg):
    est = ContactEstimator(cfg)
    pts = []
    for f in frames:
        pts += est.step(*f)
    return pts + est.finish()


@pytest.fixture(scope="module")
def analytic_stroke():
    # a pressure bump makes x = -0.01 the hottest spot of the trace
    return stroke_frames(
        n=24, noise_k=0.03, bump=lambda x: 1.0 + 0.8 * np.exp(-((x + 0.01) ** 2) / (2 * 0.004**2))
    )


@pytest.mark.parametrize("method", METHODS)
def test_analytic_stroke_gives_one_point_per_frame_on_the_trace(analytic_stroke, method):
    pts = run(analytic_stroke, EstimatorConfig(method=method))
    frames = [p.frame_index for p in pts]
    # one point per frame (a region that waited for its spot may come after later ones)
    assert len(frames) == len(set(frames))
    assert len(pts) >= 15
    pos = np.array([p.position for p in pts])
    # the trace's centre line is y = 0 on the plane z = Z0
    assert np.all(np.abs(pos[:, 2] - Z0) < 1e-9)
    lateral = np.abs(pos[:, 1])
    assert lateral.mean() < (0.0015 if method == "temperature" else 0.001)
    for p in pts:
        assert p.time_s == pytest.approx(p.frame_index / 10.0)
        assert p.decided_at >= p.frame_index
        assert np.allclose(p.normal, [0, 0, -1], atol=1e-6)  # facing the sensor at the origin
        assert 0.0 <= p.confidence <= 1.0


def test_divergence_is_not_drawn_to_the_hot_spot_like_temperature(analytic_stroke):
    # along the stroke the finger moves 3 mm per frame; a hot spot pulls method 2's points
    true_x = {f[0]: -0.04 + 0.003 * f[0] for f in analytic_stroke}

    def along_error(method, refines="both"):
        pts = run(analytic_stroke, EstimatorConfig(method=method, heat_refines=refines))
        return np.array([p.position[0] - true_x[p.frame_index] for p in pts])

    # Eq. 2's point itself (the paper): the hot spot pulls method 2, not method 3
    t_err, d_err = along_error("temperature"), along_error("divergence")
    assert np.std(np.diff(d_err)) < np.std(np.diff(t_err))
    # ours (the heat moves the point only across the track): along the track both stay at the
    # fingertip's anchor, which the capsule fit puts over the true contact
    for method in ("temperature", "divergence"):
        err = along_error(method, "lateral")
        assert np.abs(err).max() < 2e-4


def test_hover_and_lift_give_gaps_not_points():
    frames = []
    for i in range(16):
        fx = -0.02 + 0.003 * i
        hovering = i < 3
        obj = plane_points(0.05, 0.0007, jitter_m=0.0001, seed=i)
        if not hovering:
            obj = visible(obj, (fx, 0.0))
        t = trace_temperature(obj, fx) if not hovering else np.full(len(obj), 22.0)
        hand = capsule_finger_points((fx, 0.0), gap_m=0.02 if hovering else 0.0, spacing_m=0.001)
        frames.append((i, i / 10.0, obj, t, hand))
    # two frames with the finger lifted away at the end: the last touches are decided from them
    for i in (16, 17):
        obj = plane_points(0.05, 0.0007, jitter_m=0.0001, seed=i)
        frames.append((i, i / 10.0, obj, trace_temperature(obj, -0.02 + 0.003 * 15), np.empty((0, 3))))
    pts = run(frames, EstimatorConfig(method="divergence"))
    got = {p.frame_index for p in pts}
    assert not got & {0, 1, 2, 16, 17}
    assert {13, 14, 15} <= got  # decided once the finger left
    assert np.all(np.abs(np.array([p.position[1] for p in pts])) < 0.0015)


def test_cooling_rates_fit_slopes_with_gaps():
    t = np.arange(6) * 0.1
    y = np.c_[22 - 1.5 * t, 30 - 0.5 * t, 25 + 0 * t]
    y[2, 1] = np.nan
    y[1:, 2] = np.nan
    r = cooling_rates(t, y, 3)
    assert r[0] == pytest.approx(-1.5)
    assert r[1] == pytest.approx(-0.5)
    assert np.isnan(r[2])


def test_bad_frames_are_refused():
    est = ContactEstimator()
    est.step(0, 0.0, np.zeros((2, 3)), np.zeros(2), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="does not follow"):
        est.step(1, 0.0, np.zeros((2, 3)), np.zeros(2), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="finite"):
        est.step(2, 1.0, np.zeros((2, 3)), np.array([1.0, np.nan]), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="method"):
        EstimatorConfig(method="magic")


# ---------------------------------------------------------------- the simulated teaching cell


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory):
    from thermoteach_app.core.recording import record
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    cfg = SimulationConfig(length_m=0.06, depth_scale=0.35, rgb_scale=0.25, hover_s=0.3, tail_s=0.5, seed=4)
    path = tmp_path_factory.mktemp("sim") / "line"
    record(SimulatedCell(cfg), path)
    return path


@pytest.fixture(scope="module")
def sim_paths(sim_recording):
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.recording import Recording
    from thermoteach_app.core.segmentation import ClassicalSegmenter, segment

    rec = Recording.open(sim_recording)
    frames = {"truth": [], "classical": []}
    segmenter = ClassicalSegmenter()
    for i in range(len(rec)):
        frame, truth = rec.frame(i), rec.truth(i)
        cloud = fuse_frame(frame, rec.rig)
        for seg in frames:
            labels = segment(cloud, seg, truth_pixel_labels=truth.labels, segmenter=segmenter)
            frames[seg].append((frame.index, frame.time_s, *split_cloud(cloud, labels)))
    out = {}
    for seg, fr in frames.items():
        for method in ("anchor", "divergence"):
            for anchor_method in ("fingertip", "ring"):
                cfg = EstimatorConfig(
                    method=method,
                    anchor_method=anchor_method,
                    heat_refines="lateral" if anchor_method == "fingertip" else "both",
                )
                key = method if anchor_method == "fingertip" else f"{method}_ring"
                out[seg, key] = contact_path_from_points(run(fr, cfg), [f[0] for f in fr], rec.rig, cfg)
    fr = frames["truth"]
    # the smoother's own effect shows on Eq. 2's points (``both``: along the track too) decided
    # at the paper's single pairing (no footprint test); the default moves points across the
    # track only and waits for the footprint to be seen
    for key, smooth, refines in (
        ("spatiotemporal", True, "both"),
        ("spatiotemporal_raw", False, "both"),
        ("spatiotemporal_lateral", True, "lateral"),
    ):
        paper = {"min_footprint_visible": 0.0} if refines == "both" else {}
        cfg = EstimatorConfig(method="spatiotemporal", smooth_track=smooth, heat_refines=refines, **paper)
        out["truth", key] = contact_path_from_points(run(fr, cfg), [f[0] for f in fr], rec.rig, cfg)
    # the paper's configuration (ring anchors, Eq. 2's point): the smoother (what it is made for,
    # not the default) against divergence
    for key, method in (("spatiotemporal_ring", "spatiotemporal"), ("divergence_ring_both", "divergence")):
        cfg = EstimatorConfig(method=method, anchor_method="ring", heat_refines="both", smooth_track=True)
        out["truth", key] = contact_path_from_points(run(fr, cfg), [f[0] for f in fr], rec.rig, cfg)
    return rec, out


@pytest.mark.parametrize("seg", ["truth", "classical"])
def test_simulated_stroke_against_ground_truth(sim_paths, seg):
    rec, paths = sim_paths
    stroke = rec.stroke_truth()
    div = paths[seg, "divergence"]
    anc = paths[seg, "anchor"]
    e_div = evaluate_points(div.positions_sensor_m, stroke.polyline_sensor)
    e_anc = evaluate_points(anc.positions_sensor_m, stroke.polyline_sensor)
    e_div_ring, e_anc_ring = (
        evaluate_points(paths[seg, k].positions_sensor_m, stroke.polyline_sensor)
        for k in ("divergence_ring", "anchor_ring")
    )
    assert e_div.n_points >= 10 and e_div_ring.n_points >= 10
    # with the paper's ring anchors the heat trace beats the occlusion-biased anchors by far
    # (paper Table 2: 2.2 vs 9.0 mm)
    assert e_div_ring.mean_deviation_mm < 1.5
    assert e_anc_ring.mean_deviation_mm > 3 * e_div_ring.mean_deviation_mm
    # the fingertip's capsule puts the anchor itself near the true contact
    assert e_anc.mean_deviation_mm < 0.6
    assert e_div.mean_deviation_mm < 1.0
    # points come from frames in contact (the touch threshold admits a frame or two of the
    # finger's last millimetres of approach)
    touching = [rec.truth(int(fi)).contact_point_sensor is not None for fi in div.frame_indices]
    assert sum(not t for t in touching) <= 2
    # and the points advance along the stroke in time
    t_true = stroke.times_s[
        np.argmin(
            np.linalg.norm(stroke.polyline_sensor[None] - div.positions_sensor_m[:, None], axis=2), axis=1
        )
    ]
    assert np.all(np.diff(t_true) > -0.15)
    assert div.gaps and set(div.gaps).isdisjoint(div.frame_indices.tolist())


def test_spatiotemporal_track_smoothing_against_ground_truth(sim_paths):
    rec, paths = sim_paths
    poly = rec.stroke_truth().polyline_sensor
    raw, smooth, div = (paths["truth", k] for k in ("spatiotemporal_raw", "spatiotemporal", "divergence"))
    # the smoother releases every point the raw method found, for the same frames
    assert smooth.frame_indices.tolist() == raw.frame_indices.tolist()
    e = {
        k: evaluate_points(p.positions_sensor_m, poly)
        for k, p in (("raw", raw), ("smooth", smooth), ("div", div))
    }
    # along the anchors' motion the steps become regular and the points move nearer the true stroke
    assert e["smooth"].step_length_std_mm < 0.6 * e["raw"].step_length_std_mm
    # with the paper's ring anchors the smoothed points beat divergence by 20 % and more
    ring_st, ring_div = (
        evaluate_points(paths["truth", k].positions_sensor_m, poly)
        for k in ("spatiotemporal_ring", "divergence_ring_both")
    )
    assert ring_st.mean_deviation_mm < 0.8 * ring_div.mean_deviation_mm
    assert ring_st.step_length_std_mm < ring_div.step_length_std_mm
    # the default (fingertip anchors, the heat moves points across the track only) beats
    # divergence too (by 13 % on this quarter-resolution stroke; the sweep of bench_viewpoints.py
    # measures the margin); along the track both follow the same anchors, their steps as regular
    lat = evaluate_points(paths["truth", "spatiotemporal_lateral"].positions_sensor_m, poly)
    assert lat.mean_deviation_mm < e["div"].mean_deviation_mm
    assert abs(lat.step_length_std_mm - e["div"].step_length_std_mm) < 0.1
    assert e["smooth"].max_deviation_mm < e["raw"].max_deviation_mm
    # still on the surface: within the depth noise of an observed object point (the raw ones)
    gap = np.linalg.norm(smooth.positions_sensor_m - raw.positions_sensor_m, axis=1)
    assert np.all(gap < 0.005)


def test_thin_keeps_n_points_evenly_in_time(sim_paths):
    _, paths = sim_paths
    p = paths["truth", "divergence"]
    th = thin_contact_path(p, 8)
    assert len(th) == 8
    assert th.times_s[0] == p.times_s[0]
    # equal steps of a whole number of frames, spanning as much of the path as that allows
    steps = np.diff(th.times_s)
    frame_dt = np.median(np.diff(p.times_s))
    k = np.floor((p.times_s[-1] - p.times_s[0]) / frame_dt / 7 + 1e-6)
    assert np.allclose(steps, k * frame_dt)
    assert p.times_s[-1] - th.times_s[-1] < 7 * frame_dt + 1e-9
    assert th.parameters["thinned_to"] == 8
    with pytest.raises(ValueError):
        thin_contact_path(p, 1)


def test_cli_process_and_evaluate(sim_recording, tmp_path, capsys):
    out = tmp_path / "path.json"
    assert main(["process", str(sim_recording), "--segmentation", "truth", "--out", str(out), "--quiet"]) == 0
    path = load_contact_path(out)
    assert path.method == "divergence" and len(path) >= 10
    assert path.parameters["segmentation"] == "truth"
    assert path.parameters["estimator"]["ring_inner_m"] == EstimatorConfig().ring_inner_m
    capsys.readouterr()
    assert main(["evaluate", str(out), "--truth", str(sim_recording), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_points"] == len(path)
    assert 0 < d["mean_deviation_mm"] < 1.5
    assert d["max_deviation_mm"] >= d["mean_deviation_mm"]
    assert d["step_length_std_mm"] >= 0
    assert main(["evaluate", str(out), "--truth", str(sim_recording)]) == 0
    assert "mean deviation" in capsys.readouterr().out


def test_cli_bad_recording_is_one_line(tmp_path, capsys):
    bad = tmp_path / "rec"
    bad.mkdir()
    (bad / "metadata.json").write_text("{ not json")
    assert main(["process", str(bad), "--out", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "metadata.json" in err[0]
    assert main(["process", str(tmp_path / "missing"), "--out", str(tmp_path / "p.json")]) == 2
    assert "no such recording" in capsys.readouterr().err


def test_cli_offers_every_method():
    from thermoteach_app.cli.process import METHODS as CLI_METHODS

    assert CLI_METHODS == METHODS


def test_a_region_covered_by_the_palm_is_decided_once_uncovered():
    # the finger slides along +x, a palm trails over the fresh trace: object points 4 to 25 mm
    # behind the finger are hidden in frames 4-13, then the palm lifts and the trace shows
    frames = []
    rng = np.random.default_rng(5)
    for i in range(24):
        fx = -0.03 + 0.003 * i
        obj = visible(plane_points(0.06, 0.0007, jitter_m=0.0001, seed=i), (fx, 0.0))
        if 4 <= i <= 13:
            behind = fx - obj[:, 0]
            obj = obj[~((behind > 0.004) & (behind < 0.025) & (np.abs(obj[:, 1]) < 0.012))]
        t = trace_temperature(obj, fx) + rng.normal(0.0, 0.03, len(obj))
        frames.append((i, i / 10.0, obj, t, capsule_finger_points((fx, 0.0), spacing_m=0.001)))
    cfg = EstimatorConfig(method="divergence", anchor_fallback=False)
    est = ContactEstimator(cfg)
    pts = []
    for f in frames:
        pts += est.step(*f)
    pts += est.finish()
    got = {p.frame_index: p for p in pts}
    # frames whose spot the palm covered when the finger had moved on were tried again and
    # decided from the heat once it lifted
    assert est.stats.regions_retried > 0
    assert {2, 3, 4, 5, 6, 7} <= set(got)
    assert all(got[k].source == "heat" for k in got)
    assert np.all(np.abs([p.position[1] for p in pts]) < 0.0015)
    # the single attempt of the paper (no waiting) loses them
    once = ContactEstimator(cfg.replace(region_max_age_s=0.001))
    lost = []
    for f in frames:
        lost += once.step(*f)
    lost += once.finish()
    assert len(lost) < len(pts)


def _lifted_trace_temperature(
    points, finger_x, lift_x, *, speed=0.03, sigma=0.004, amp0=7.0, dwell=0.4, patch_m=0.004
):
    """A straight trace along +x on y = 0 whose finger lifted at ``lift_x`` (``finger_x`` runs on
    with time, laying no heat beyond the lift). A point is heated while the contact patch
    (radius ``patch_m``) passes over it: fully a patch radius behind the finger's last centre,
    half at it, not at all a patch radius ahead; the excess decays with the age as in
    :func:`trace_temperature`."""
    x, y = points[:, 0], points[:, 1]
    end = min(finger_x, lift_x)
    tau = np.maximum(finger_x - np.minimum(x, end), 0.0) / speed
    covered = np.clip((end + patch_m - x) / (2 * patch_m), 0.0, 1.0)
    amp = amp0 * np.sqrt(dwell / (tau + dwell)) * covered
    return 22.0 + amp * np.exp(-(y**2) / (2 * sigma**2))


def _hidden_finger_frames(first_frame: int = 0):
    """The finger slides along +x at 30 mm/s (10 Hz) from frame ``first_frame``; in frames
    10-14 the knuckles hide it and the spot from the sensor (no fingertip points, no object
    points around it), it lifts after frame 14 while still hidden (frames 15-19), then the
    hand leaves: the trace ends at frame 14. Returns (frames, true finger x per touch frame)."""
    rng = np.random.default_rng(6)
    lift_x = -0.03 + 0.003 * 14
    start_x = -0.03 + 0.003 * first_frame
    knuckles = capsule_finger_points((0.0, 0.0), gap_m=0.04, spacing_m=0.001)
    frames, truth_x = [], {}
    for i in range(first_frame, 30):
        fx = -0.03 + 0.003 * i
        obj = plane_points(0.06, 0.0008, jitter_m=0.0001, seed=i)
        if i < 10:
            obj = visible(obj, (fx, 0.0))
            hand = capsule_finger_points((fx, 0.0), spacing_m=0.001)
        elif i < 20:
            obj = obj[np.hypot(obj[:, 0] - fx, obj[:, 1]) > 0.012]
            hand = knuckles + [fx, 0.0, 0.0]
        else:
            hand = np.empty((0, 3))
        if i < 15:
            truth_x[i] = fx
        t = _lifted_trace_temperature(obj, fx, min(fx, lift_x)) + rng.normal(0.0, 0.03, len(obj))
        t[obj[:, 0] < start_x - 0.004] = 22.0 + rng.normal(
            0.0, 0.03, np.count_nonzero(obj[:, 0] < start_x - 0.004)
        )
        frames.append((i, i / 10.0, obj, t, hand))
    return frames, truth_x


def test_a_fingertip_hidden_by_the_hand_is_followed_and_confirmed_by_the_heat():
    frames, truth_x = _hidden_finger_frames()
    for method in ("divergence", "spatiotemporal"):
        cfg = EstimatorConfig(method=method)
        est = ContactEstimator(cfg)
        pts = []
        for f in frames:
            pts += est.step(*f)
        pts += est.finish()
        got = {p.frame_index: p for p in pts}
        hidden = {k for k, p in got.items() if p.source == "hidden"}
        assert est.stats.frames_hidden >= 5, method
        # every hidden touch frame got its point from the heat, none after the lift
        assert hidden == set(range(10, 15)), (method, sorted(hidden))
        for k in hidden:
            p = got[k].position
            assert abs(p[1]) < 0.0015, (method, k, p)
            assert abs(p[0] - truth_x[k]) < 0.002, (method, k, p[0], truth_x[k])
            assert abs(p[2] - Z0) < 0.0005
        assert not (set(got) & set(range(15, 30)))
        # without following the hidden finger those frames get nothing
        off = ContactEstimator(cfg.replace(hidden_max_s=0.0))
        lost = []
        for f in frames:
            lost += off.step(*f)
        lost += off.finish()
        assert not ({p.frame_index for p in lost} & set(range(10, 15)))


def test_a_short_track_is_followed_only_while_its_prediction_is_sure():
    # the finger touches at frame 7: three anchors (0.2 s) before it is hidden. A straight
    # line through three points predicts the onward position with the standard error of
    # simple linear regression, s sqrt(1/n + (dt - mean t)^2 / Sxx); with s the fingertip's
    # least error (its anchors here are exact) that is 0.46, 0.66, 0.87, 1.08, 1.28 mm at
    # 0.1-0.5 s: under a 1 mm bound frames 10-12 are followed, 13 and 14 are not
    from thermoteach_app.core.estimator.hidden import ANCHOR_SIGMA_M as _ANCHOR_SIGMA_M

    t_fit = np.array([-0.2, -0.1, 0.0])
    sxx = float(np.sum((t_fit - t_fit.mean()) ** 2))
    se = {
        k: _ANCHOR_SIGMA_M * np.sqrt(1 / 3 + ((k - 9) / 10 - t_fit.mean()) ** 2 / sxx) for k in range(10, 15)
    }
    cfg = EstimatorConfig(method="divergence", anchor_fallback=False, hidden_max_sigma_m=0.001)
    expected = {k for k, v in se.items() if v <= cfg.hidden_max_sigma_m}
    assert expected == {10, 11, 12}
    frames, truth_x = _hidden_finger_frames(first_frame=7)
    for bound, want in ((cfg.hidden_max_sigma_m, expected), (float("inf"), set(range(10, 15)))):
        est = ContactEstimator(cfg.replace(hidden_max_sigma_m=bound))
        pts = []
        for f in frames:
            pts += est.step(*f)
        pts += est.finish()
        hidden = {p.frame_index for p in pts if p.source == "hidden"}
        assert hidden == want, (bound, sorted(hidden))
        # frames 10-19 were followed; those after frame 12 (the lifted ones 15-19 too) left out
        assert est.stats.frames_hidden == 10
        assert est.stats.hidden_uncertain == (7 if want == expected else 0)
        for p in pts:
            if p.source == "hidden":
                assert abs(p.position[0] - truth_x[p.frame_index]) < 0.002


def test_contact_is_the_inverse_variance_mean_of_anchor_and_heat_across_the_track():
    # the trace runs 2 mm beside the fingertip (a heat point the anchor disagrees with): the
    # contact point lies at weight * 2 mm, weight = sa^2 / (sa^2 + sh^2), along the track at
    # the anchor
    offset = 0.002
    frames = []
    for i in range(24):
        fx = -0.04 + 0.003 * i
        obj = visible(plane_points(0.07, 0.0007, jitter_m=1e-4, seed=i), (fx, 0.0))
        t = trace_temperature(obj - np.array([0.0, offset, 0.0]), fx)
        frames.append((i, i / 10.0, obj, t, capsule_finger_points((fx, 0.0), spacing_m=0.001)))

    def lateral(**sigmas):
        pts = run(frames, EstimatorConfig(method="divergence", **sigmas))
        assert len(pts) >= 15
        return np.median([p.position[1] for p in pts])

    heat, anchor = lateral(heat_sigma_m=0.0), lateral(anchor_sigma_m=0.0)
    assert abs(anchor) < 2e-4  # the capsule's foot: the finger's true contact, y = 0
    assert heat == pytest.approx(offset, abs=3e-4)  # the trace's centre line
    for sa, sh in ((0.0004, 0.001), (0.001, 0.001), (0.002, 0.001)):
        w = sa**2 / (sa**2 + sh**2)
        assert lateral(anchor_sigma_m=sa, heat_sigma_m=sh) == pytest.approx(
            anchor + w * (heat - anchor), abs=5e-5
        )
    with pytest.raises(ValueError, match="both 0"):
        EstimatorConfig(anchor_sigma_m=0.0, heat_sigma_m=0.0)


def _pixels(points: np.ndarray) -> np.ndarray:
    """Depth-pixel index of sensor-frame points: a pinhole (f = 600 px) on a 2000 x 2000 grid."""
    u = np.round(600.0 * points[:, 0] / points[:, 2]).astype(np.int64) + 1000
    v = np.round(600.0 * points[:, 1] / points[:, 2]).astype(np.int64) + 1000
    return v * 2000 + u


def _touch_where_the_heat_is_not_seen(patch_in_front_m: float):
    """A fingertip touching at (0, 0), the spot outside the thermal camera's view for the whole
    stream (no thermally valid object point within 30 mm), then the hand gone for 4 s.

    The fingertip stands on a 40 mm square of surface points ``patch_in_front_m`` in front of
    the plane (0: the plane itself; 0.1: a part of the hand labelled object, as a classical
    segmentation can), which hides the plane behind it in that frame."""
    plane = plane_points(0.06, 0.0007, jitter_m=0.0001, seed=1)
    warm_seen = np.hypot(plane[:, 0], plane[:, 1]) > 0.03
    frames = []
    z = Z0 - patch_in_front_m
    patch = plane_points(0.02, 0.0007, z=z)
    finger = capsule_finger_points((0.0, 0.0), spacing_m=0.001) - np.array([0.0, 0.0, patch_in_front_m])
    cover = (np.abs(plane[:, 0]) <= 0.02 * Z0 / z) & (np.abs(plane[:, 1]) <= 0.02 * Z0 / z)
    surface = np.r_[plane[~cover], patch] if patch_in_front_m > 0 else plane
    surface = visible(surface, (0.0, 0.0)) if patch_in_front_m == 0 else surface
    thermal = plane[warm_seen & ~cover]
    frames.append((0, 0.0, thermal, np.full(len(thermal), 22.0), finger, surface))
    for i in range(1, 41):
        thermal = plane[warm_seen]
        frames.append((i, i / 10.0, thermal, np.full(len(thermal), 22.0), np.empty((0, 3)), plane))
    return frames


@pytest.mark.parametrize("in_front_m, points", [(0.0, 1), (0.1, 0)])
def test_a_fallback_anchor_on_points_in_front_of_the_surface_is_dropped(in_front_m, points):
    """The heat never sees the spot, so the fingertip's anchor is the fallback point; but when the
    surface the fingertip stood on is seen 100 mm farther once the hand has gone (same depth
    pixels), it was not the surface: no point, and the count says so."""
    est = ContactEstimator(EstimatorConfig(method="divergence"))
    pts = []
    for i, t, obj, temp, hand, surface in _touch_where_the_heat_is_not_seen(in_front_m):
        pts += est.step(
            i, t, obj, temp, hand, _pixels(obj), surface_points=surface, surface_pixels=_pixels(surface)
        )
    pts += est.finish()
    assert est.stats.frames_with_touch == 1
    assert len(pts) == points
    assert est.stats.fallbacks_in_front == 1 - points
    if points:
        (p,) = pts
        assert p.source == "anchor" and np.allclose(p.position, [0.0, 0.0, Z0], atol=5e-4)
    # without the pixels of the surface points the test cannot be made: the anchor is kept
    blind = ContactEstimator(EstimatorConfig(method="divergence"))
    kept = []
    for i, t, obj, temp, hand, surface in _touch_where_the_heat_is_not_seen(in_front_m):
        kept += blind.step(i, t, obj, temp, hand, _pixels(obj), surface_points=surface)
    kept += blind.finish()
    assert len(kept) == 1 and blind.stats.fallbacks_in_front == 0


def test_the_anchor_sigma_follows_the_view_of_the_surface():
    """sigma = grazing + (along - grazing) cos^2(theta): 1.0 mm seen along the normal, 0.06 mm grazing,
    0.40 mm at the simulated cell's 53 degrees (the sign of the normal does not matter)."""
    from thermoteach_app.core.estimator.pipeline import view_anchor_sigma_m

    a = np.array([0.02, -0.01, 0.9])
    ray = a / np.linalg.norm(a)
    side = np.cross(ray, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    for deg, want in (
        (0.0, 1.0e-3),
        (53.0, 0.06e-3 + 0.94e-3 * np.cos(np.radians(53.0)) ** 2),
        (90.0, 0.06e-3),
    ):
        n = np.cos(np.radians(deg)) * -ray + np.sin(np.radians(deg)) * side
        assert view_anchor_sigma_m(a, n, 1.0e-3, 0.06e-3) == pytest.approx(want, abs=1e-9)
        assert view_anchor_sigma_m(a, -n, 1.0e-3, 0.06e-3) == pytest.approx(want, abs=1e-9)
    n53 = np.cos(np.radians(53.0)) * -ray + np.sin(np.radians(53.0)) * side
    assert 1e3 * view_anchor_sigma_m(a, n53, 1e-3, 6e-5) == pytest.approx(0.400, abs=1e-3)
    assert view_anchor_sigma_m(a, None, 1.0e-3, 0.06e-3) == 1.0e-3
