import numpy as np
import pytest
from estimator_scenes import plane_points

from thermoteach_app.core.estimator.config import EstimatorConfig
from thermoteach_app.core.estimator.posterior import (
    combined_score,
    gaussian_prior,
    posterior,
    robust_z,
    score_likelihood,
    select_contact,
)
from thermoteach_app.core.estimator.regions import choose_contact, region_divergence, region_likelihood


def gaussian_field(points, center, amp, sigma):
    """Temperature 22 + A exp(-r^2/2s^2) and its analytic Laplacian A exp(.) (r^2/s^4 - 2/s^2)."""
    r2 = np.sum((points[:, :2] - center) ** 2, axis=1)
    g = amp * np.exp(-r2 / (2 * sigma**2))
    return 22.0 + g, g * (r2 / sigma**4 - 2 / sigma**2)


def test_prior_is_a_normalised_gaussian_of_the_distance():
    p = np.c_[np.linspace(0, 0.02, 21), np.zeros(21), np.zeros(21)]
    prior = gaussian_prior(p, np.zeros(3), 0.005)
    assert prior.sum() == pytest.approx(1.0)
    ratio = prior / prior[0]
    assert np.allclose(ratio, np.exp(-(p[:, 0] ** 2) / (2 * 0.005**2)))
    # far regions do not underflow to 0/0
    assert np.isfinite(gaussian_prior(p + 1.0, np.zeros(3), 0.001)).all()


def test_robust_z_and_likelihood():
    v = np.array([1.0, 2.0, 3.0, 4.0, 100.0, np.nan])
    z = robust_z(v)
    assert z[2] == pytest.approx(0.0)
    assert z[1] == pytest.approx(-1 / 1.4826)
    assert np.isnan(z[5])
    lik = score_likelihood(v, 2.0)
    assert np.nansum(lik) == pytest.approx(1.0)
    assert np.isnan(lik[5])
    assert np.nanargmax(lik) == 0
    assert lik[0] / lik[1] == pytest.approx(np.exp(2.0 / 1.4826))
    assert np.isnan(score_likelihood(np.full(3, np.nan), 1.0)).all()
    assert np.allclose(robust_z(np.ones(4)), 0.0)


def test_posterior_is_eq1_normalised():
    a, b = np.array([0.5, 0.5, 0.0]), np.array([0.0, 0.2, 0.8])
    assert np.allclose(posterior(a, b, 0.4, 0.6), (0.4 * a + 0.6 * b) / 1.0)
    with pytest.raises(ValueError, match="same shape"):
        posterior(a, b[:2], 1, 1)


def test_divergence_argmax_on_an_analytic_gaussian_trace():
    # a Gaussian spot whose most negative Laplacian is at its centre, 4 mm from the anchor
    pts = plane_points(0.03, 0.0005, jitter_m=0.0001, seed=2, z=0.0)
    center = np.array([0.004, -0.002])
    temp, true_lap = gaussian_field(pts, center, 6.0, 0.005)
    anchor = np.zeros(3)
    region = np.flatnonzero(np.linalg.norm(pts - anchor, axis=1) < 0.012)
    cfg = EstimatorConfig()
    lap = region_divergence(pts, temp, region, cfg)
    # the estimated Laplacian agrees with the closed form (degree 2 at r = 5 mm smooths a
    # sigma = 5 mm peak by 13 to 16 %)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.95
    assert np.nanmin(lap) == pytest.approx(true_lap[region].min(), rel=0.2)
    lik = region_likelihood("divergence", temp[region], lap, None, cfg)
    sel = choose_contact(pts[region], anchor, lik, cfg)
    assert sel is not None
    chosen = pts[region][sel.index]
    assert np.linalg.norm(chosen[:2] - center) < 0.001
    assert 0.0 < sel.confidence <= 1.0
    # with the prior alone the point nearest the anchor wins
    only_prior = choose_contact(pts[region], anchor, lik, cfg.replace(likelihood_weight=0.0))
    nearest = np.argmin(np.linalg.norm(pts[region] - anchor, axis=1))
    assert only_prior.index == nearest


def test_temperature_method_follows_the_hot_spot_divergence_the_sharp_one():
    # a broad hot spot (high temperature, mild curvature) and a narrow warm one (sharp curvature)
    pts = plane_points(0.02, 0.0005, z=0.0)
    hot, hot_lap = gaussian_field(pts, np.array([-0.003, 0.0]), 8.0, 0.008)
    warm, warm_lap = gaussian_field(pts, np.array([0.004, 0.0]), 4.0, 0.002)
    temp, lap_true = hot + warm - 22.0, hot_lap + warm_lap
    region = np.flatnonzero(np.linalg.norm(pts, axis=1) < 0.01)
    cfg = EstimatorConfig(prior_weight=0.05, likelihood_weight=0.95, laplacian_radius_m=0.003)
    lap = region_divergence(pts, temp, region, cfg)
    rp = pts[region]
    t_sel = choose_contact(
        rp, np.zeros(3), region_likelihood("temperature", temp[region], None, None, cfg), cfg
    )
    d_sel = choose_contact(
        rp, np.zeros(3), region_likelihood("divergence", temp[region], lap, None, cfg), cfg
    )
    assert np.linalg.norm(rp[t_sel.index] - rp[np.argmax(temp[region])]) < 0.001
    assert np.linalg.norm(rp[d_sel.index] - rp[np.argmin(lap_true[region])]) < 0.001


def test_combined_score_adds_independent_evidence():
    div = np.array([-5.0, -1.0, 0.0, 1.0, 5.0])
    rate = np.array([-1.0, -20.0, 0.0, 1.0, np.nan])
    s = combined_score(div, rate, 1.0)
    assert s[1] < s[0]  # the fast-cooling point overtakes the sharper one
    assert s[1] == pytest.approx(-1 / 1.4826 - 19.5 / 1.4826)
    assert s[4] == pytest.approx(robust_z(div)[4])  # unknown rate contributes 0
    with pytest.raises(ValueError, match="needs the divergence"):
        region_likelihood("divergence", div, None, None, EstimatorConfig())


def test_select_contact_skips_unresolved_points_and_empty_regions():
    pts = np.c_[np.arange(4) * 0.001, np.zeros(4), np.zeros(4)]
    prior = gaussian_prior(pts, pts[0], 0.005)
    lik = np.array([np.nan, 0.2, 0.3, 0.5])
    sel = select_contact(pts, prior, lik, prior_weight=0.0, likelihood_weight=1.0, confidence_radius_m=0.0015)
    assert sel.index == 3
    assert sel.confidence == pytest.approx((0.3 + 0.5) / 1.0)
    assert (
        select_contact(
            pts, prior, np.full(4, np.nan), prior_weight=1, likelihood_weight=1, confidence_radius_m=1
        )
        is None
    )
