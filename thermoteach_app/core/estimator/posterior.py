"""Prior (section 5.3), likelihood (section 6.3), posterior (Eq. 1) and contact point (Eq. 2).

Eq. 3 and Eq. 11 are written as integrals; they are used as pointwise densities normalised
over the candidate region (method.md, "known defects"): every prior and likelihood here sums
to 1 over the region's points, so that the weights w1 and w2 of Eq. 1 compare like with like.

The likelihood of a point is ``exp(-s * z)`` normalised, where z is the robust z-score (median
and 1.4826 * MAD over the region) of the point's score: the divergence (method 3, lower is
likelier: the point loses heat fastest), minus the temperature (method 2), or the divergence
combined with the cooling rate (ours). A z-score makes the likelihood independent of the
trace's amplitude (which changes with material, pressure and age) and of the units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: The MAD of a normal distribution times this is its standard deviation.
_MAD_TO_SIGMA = 1.4826


def gaussian_prior(
    points: NDArray[np.floating], anchor: NDArray[np.floating], sigma_m: float
) -> NDArray[np.float64]:
    """Prior density of each candidate point: Gaussian in its distance to the anchor, normalised.

    Parameters
    ----------
    points:
        (K, 3) candidate points, metres.
    anchor:
        (3,) anchor point, metres, same frame.
    sigma_m:
        Standard deviation of the Gaussian, metres.

    Returns
    -------
    (K,) float64, non-negative, summing to 1 (K >= 1).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d2 = np.sum((p - np.asarray(anchor, dtype=np.float64).reshape(3)) ** 2, axis=1)
    # Subtracting the smallest exponent keeps the farthest regions from underflowing to 0/0.
    e = -(d2 - d2.min()) / (2.0 * sigma_m * sigma_m) if len(p) else d2
    w = np.exp(e)
    return w / w.sum() if len(p) else w


def robust_z(values: NDArray[np.floating]) -> NDArray[np.float64]:
    """Robust z-scores ``(v - median) / (1.4826 MAD)`` over the finite values; NaN stays NaN.

    A spread of 0 (all values equal) falls back to the standard deviation, and if that is 0
    too every finite z is 0.
    """
    v = np.asarray(values, dtype=np.float64)
    z = np.full(v.shape, np.nan)
    ok = np.isfinite(v)
    if not ok.any():
        return z
    med = float(np.median(v[ok]))
    spread = _MAD_TO_SIGMA * float(np.median(np.abs(v[ok] - med)))
    if spread <= 0:
        spread = float(np.std(v[ok]))
    z[ok] = (v[ok] - med) / spread if spread > 0 else 0.0
    return z


def score_likelihood(score: NDArray[np.floating], sharpness: float) -> NDArray[np.float64]:
    """Likelihood falling with the score: ``exp(-sharpness * robust_z(score))``, normalised.

    Points whose score is NaN (a Laplacian that could not be resolved) get a NaN likelihood:
    they are not eligible as contact points. If no score is finite the result is all NaN.
    """
    z = robust_z(score)
    out = np.full(z.shape, np.nan)
    ok = np.isfinite(z)
    if not ok.any():
        return np.full(z.shape, np.nan)
    e = -sharpness * z[ok]
    w = np.exp(e - e.max())
    out[ok] = w / w.sum()
    return out


def combined_score(
    divergence: NDArray[np.floating], cooling_rate: NDArray[np.floating], cooling_weight: float
) -> NDArray[np.float64]:
    """Score of method ``spatiotemporal``: ``z(divergence) + w * z(dT/dt)``.

    By the heat equation ``dT/dt = alpha * Laplacian(T)`` both are, up to the factor alpha and
    to the heat lost into the bulk, measures of how fast a point loses heat: the freshest and
    most concentrated heat (the contact point just left) has the most negative of both. The
    two are measured independently (one from space at one instant, one from time at one
    point), so their noises add in quadrature while their signals add. A point whose cooling
    rate is unknown (NaN: not tracked long enough) contributes ``z = 0`` for it. Points with an
    unresolved divergence stay NaN (not eligible).
    """
    zd = robust_z(divergence)
    zc = robust_z(cooling_rate)
    zc = np.where(np.isfinite(zc), zc, 0.0)
    return zd + cooling_weight * zc


def posterior(
    prior: NDArray[np.floating],
    likelihood: NDArray[np.floating],
    prior_weight: float,
    likelihood_weight: float,
) -> NDArray[np.float64]:
    """Eq. 1, normalised: ``(w1 * prior + w2 * likelihood) / (w1 + w2)``; sums to 1 when both inputs do."""
    p = np.asarray(prior, dtype=np.float64)
    q = np.asarray(likelihood, dtype=np.float64)
    if p.shape != q.shape:
        raise ValueError(f"prior {p.shape} and likelihood {q.shape} must have the same shape")
    return (prior_weight * p + likelihood_weight * q) / (prior_weight + likelihood_weight)


@dataclass(frozen=True)
class Selection:
    """The contact point chosen in a region (Eq. 2).

    Attributes
    ----------
    index:
        Index of the chosen point in the region (the argmax).
    position:
        (3,) the contact point, metres: the argmax, or with ``refine_radius_m > 0`` the
        posterior-weighted mean of the eligible points within that radius of it.
    confidence:
        Share of the posterior within ``confidence_radius_m`` of it, in [0, 1].
    posterior:
        (K,) the normalised posterior.
    """

    index: int
    position: NDArray[np.float64]
    confidence: float
    posterior: NDArray[np.float64]


def select_contact(
    points: NDArray[np.floating],
    prior: NDArray[np.floating],
    likelihood: NDArray[np.floating],
    *,
    prior_weight: float,
    likelihood_weight: float,
    confidence_radius_m: float,
    refine_radius_m: float = 0.0,
) -> Selection | None:
    """Eq. 2: the argmax of the posterior over the points whose likelihood is defined.

    On a sampled, noisy cloud the argmax jumps between neighbouring points with the noise of
    the likelihood; with ``refine_radius_m > 0`` the contact point is the posterior-weighted
    mean of the eligible points within that radius of the argmax (the mode of the posterior
    smoothed over that radius), which averages the noise of those points.

    Parameters
    ----------
    points:
        (K, 3) region points, metres.
    prior, likelihood:
        (K,) densities normalised over the region; NaN likelihood everywhere means no usable
        observation: None.
    prior_weight, likelihood_weight:
        w1, w2.
    confidence_radius_m:
        Radius of the posterior mass that gives the confidence.
    refine_radius_m:
        Radius of the refinement (0: the argmax point itself).
    """
    q = np.asarray(likelihood, dtype=np.float64)
    if len(q) == 0 or not np.isfinite(q).any():
        return None
    post = posterior(prior, np.where(np.isfinite(q), q, 0.0), prior_weight, likelihood_weight)
    eligible = np.isfinite(q)
    masked = np.where(eligible, post, -np.inf)
    k = int(np.argmax(masked))
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    d2 = np.sum((p - p[k]) ** 2, axis=1)
    near = d2 <= confidence_radius_m**2
    total = float(post.sum())
    conf = float(post[near].sum() / total) if total > 0 else 0.0
    position = p[k].copy()
    if refine_radius_m > 0:
        local = eligible & (d2 <= refine_radius_m**2)
        w = post[local]
        if w.sum() > 0:
            position = (w[:, None] * p[local]).sum(axis=0) / w.sum()
    return Selection(index=k, position=position, confidence=min(max(conf, 0.0), 1.0), posterior=post)
