import numpy as np
import pytest
from estimator_scenes import stroke_frames

from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.pipeline import ContactEstimator, ContactPoint
from thermoteach_app.core.estimator.smoothing import FixedLagSmoother, smooth_offsets


def kalman_rts(t, z, q, sigma):
    """Independent reference: scalar random-walk Kalman filter and RTS pass, diffuse start."""
    n = len(t)
    xf = np.zeros_like(z)
    pf = np.zeros(n)
    xp = np.zeros_like(z)
    pp = np.zeros(n)
    x, p = np.zeros(z.shape[1]), 1e12
    for k in range(n):
        if k:
            p = p + q * (t[k] - t[k - 1])
        xp[k], pp[k] = x, p
        gain = p / (p + sigma**2)
        x = x + gain * (z[k] - x)
        p = p * sigma**2 / (p + sigma**2)  # (1 - gain) p without the cancellation
        xf[k], pf[k] = x, p
    xs = xf.copy()
    for k in range(n - 2, -1, -1):
        c = pf[k] / pp[k + 1]
        xs[k] = xf[k] + c * (xs[k + 1] - xp[k + 1])
    return xs


def test_smooth_offsets_is_the_rts_smoother():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.05, 0.3, 40))
    z = rng.normal(0.0, 1e-3, (40, 3)) + np.linspace(0, 2e-3, 40)[:, None]
    got = smooth_offsets(t, z, 1e-7, 5e-4)
    ref = kalman_rts(t, z, 1e-7, 5e-4)
    assert np.allclose(got, ref, rtol=0, atol=1e-12)


def test_smooth_offsets_keeps_a_constant_and_averages_noise():
    t = np.arange(60) * 0.1
    const = np.tile([8e-3, -1e-3, 0.0], (60, 1))
    assert np.allclose(smooth_offsets(t, const, 1e-7, 5e-4), const, atol=1e-15)
    rng = np.random.default_rng(0)
    noisy = const + rng.normal(0, 5e-4, const.shape)
    err_raw = np.abs(noisy - const).mean()
    err = np.abs(smooth_offsets(t, noisy, 1e-7, 5e-4) - const).mean()
    assert err < 0.4 * err_raw
    with pytest.raises(ValueError, match="increasing"):
        smooth_offsets(t[::-1], const, 1e-7, 5e-4)
    with pytest.raises(ValueError, match="positive"):
        smooth_offsets(t, const, 0.0, 5e-4)


def _points(t, pos):
    return [
        ContactPoint(i, float(ti), p, np.array([0.0, 0.0, 1.0]), 1.0, i + 3)
        for i, (ti, p) in enumerate(zip(t, pos, strict=True))
    ]


def test_fixed_lag_release_and_agreement_with_the_whole_stroke():
    rng = np.random.default_rng(1)
    t = np.arange(30) * 0.1
    anchors = np.c_[0.03 * t, np.full(30, 8e-3), np.zeros(30)]  # 30 mm/s, 8 mm beside the line
    truth = np.c_[0.03 * t, np.zeros(30), np.zeros(30)]
    raw = truth + np.c_[rng.normal(0, 1e-3, (30, 2)), np.zeros(30)]
    sm = FixedLagSmoother(1e-7, 5e-4, lag_s=10.0, history_s=10.0, break_s=1.0)
    for p, a in zip(_points(t, raw), anchors, strict=True):
        out = sm.push(p, a)
        assert out == []  # nothing is 10 s old yet
    released = sm.flush()
    assert [p.frame_index for p in released] == list(range(30))
    pos = np.array([p.position for p in released])
    ref = anchors + smooth_offsets(t, raw - anchors, 1e-7, 5e-4)
    assert np.allclose(pos, ref, atol=1e-12)
    # smoothing along the anchors' motion: steps regular, points nearer the truth
    assert np.std(np.linalg.norm(np.diff(pos, axis=0), axis=1)) < 0.5 * np.std(
        np.linalg.norm(np.diff(raw, axis=0), axis=1)
    )
    assert np.abs(pos[:, 1]).mean() < 0.6 * np.abs(raw[:, 1]).mean()

    # with a lag of 0.5 s, point k comes out once a point 0.5 s later went in, in time order
    sm = FixedLagSmoother(1e-7, 5e-4, lag_s=0.5, history_s=3.0, break_s=1.0)
    seen = []
    for k, (p, a) in enumerate(zip(_points(t, raw), anchors, strict=True)):
        for q in sm.push(p, a):
            assert t[k] - q.time_s >= 0.5 - 1e-9
            seen.append(q.frame_index)
    seen += [q.frame_index for q in sm.flush()]
    assert seen == list(range(30))


def test_fixed_lag_breaks_tracks_at_a_long_gap():
    t = np.r_[np.arange(10) * 0.1, 5.0 + np.arange(10) * 0.1]
    pos = np.c_[t, np.zeros(20), np.zeros(20)]
    anchors = pos + [0.0, 8e-3, 0.0]
    sm = FixedLagSmoother(1e-7, 5e-4, lag_s=1.0, history_s=3.0, break_s=1.0)
    out = []
    for k, (p, a) in enumerate(zip(_points(t, pos), anchors, strict=True)):
        got = sm.push(p, a)
        if k == 10:  # the first point after the gap releases the whole first track
            assert [q.frame_index for q in got] == list(range(10))
        out += got
    assert sm.expire(5.9, 0.5) == []
    last = sm.expire(8.0, 0.5)  # 2.9 s after the last point: nothing can join any more
    assert [q.frame_index for q in last] == list(range(10, 20))
    assert np.allclose(np.array([q.position for q in out + last]), pos, atol=1e-12)


def test_estimator_bounds_numba_threads_and_restores_them(monkeypatch):
    import numba

    import thermoteach_app.core.estimator.pipeline as pipeline

    seen = []
    real = pipeline.region_stencil

    def spy(*args, **kwargs):
        seen.append(numba.get_num_threads())
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, "region_stencil", spy)
    frames = stroke_frames(n=12, noise_k=0.03)
    before = numba.get_num_threads()
    est = ContactEstimator(EstimatorConfig(method="divergence", numba_threads=1))
    for f in frames:
        est.step(*f)
    assert seen and set(seen) == {1}
    assert numba.get_num_threads() == before
    seen.clear()
    est = ContactEstimator(EstimatorConfig(method="divergence", numba_threads=0))
    for f in frames:
        est.step(*f)
    assert seen and set(seen) == {before}
    with pytest.raises(ValueError, match="numba_threads"):
        EstimatorConfig(numba_threads=-1)
    with pytest.raises(ValueError, match="track_noise_m"):
        EstimatorConfig(track_noise_m=0.0)
