"""Surface Laplacian ("divergence", paper section 6) of a temperature field on a point cloud.

Two estimators, both built as a sparse stencil ``S`` (rows: evaluated points, columns: cloud points,
K/m^2 per K) so that the Laplacian of a new temperature frame is one product ``S @ values``:

``gfdm`` (default)
    Tangent-plane generalised finite differences. For each point p0 with neighbours p_j
    (offsets D_j, distance d_j): the normal is the smallest principal axis of the weighted
    covariance of D; tangent coordinates s_j, t_j (scaled by h, the radius or, in k-NN mode, the
    farthest neighbour's distance); a weighted least-squares fit of the Taylor basis
    [1, s, t, s^2/2, t^2/2, s t] (degree 2; degree 3 and 4 add the higher terms ``s^p t^q/(p! q!)``)
    with a *free* constant (u0 is a noisy sample, not an exact value); weights exp(-(2 d/h)^2) by
    default, or scaled to the local point spacing (``LaplacianConfig.weight``);
    Laplacian = (c_ss + c_tt) / h^2. In the tangent-plane (Monge) parametrisation the metric is
    I + O(s^2) with zero first derivatives at p0, so u_ss + u_tt there *is* the Laplace-Beltrami
    operator: the result does not depend on the orientation of the surface and holds on curved
    surfaces (tested on a cylinder). Degree d reproduces polynomials of degree <= d exactly.
``paper``
    The paper's per-axis elimination (Eq. 7-10) as literally as it can be read; see
    :func:`build_laplacian_stencil` for the reading and its known defects. For comparison only.

A point is unresolvable (NaN, ``valid = False``) when it has too few neighbours, when its
neighbours' tangent directions leave an angular gap wider than ``max_angular_gap_rad`` (an empty
tangent quadrant, for some orientation of the quadrants: tested this way so that the mask does not
depend on how the tangent axes were chosen), or when the normal equations are not safely positive
definite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp

Method = Literal["gfdm", "paper"]

DEFAULT_RADIUS_M = 0.005
"""Default neighbourhood radius (m).

Why 5 mm: finger traces are Gaussians with sigma 3 to 5 mm (method notes); the fit's smoothing
bias grows like (r/sigma)^2, and at r = 5 mm it is -16 % (degree 2) and -1.3 % (degree 4) at the peak
of a sigma = 5 mm source on the paper's board, while a 5 mm disc still holds about 30 points at a
tenth of the paper's 0.5 mm grid density, enough for the 6 (degree 2) or 15 (degree 4) unknowns.
The paper's own optimum (15 mm) is that of its estimator, whose noise needs a wide neighbourhood.
"""


@dataclass(frozen=True)
class LaplacianConfig:
    """Tuning of the Laplacian estimators; the defaults suit sub-millimetre clouds of finger traces.

    Attributes
    ----------
    weight : {"gaussian", "adaptive", "inverse_distance"}
        Least-squares weight of a neighbour at distance d (h: the radius, or in k-NN mode the
        farthest neighbour's distance).

        "gaussian" (default) exp(-(a d/h)^2): a fixed footprint that averages sensor noise over
        the whole radius (0.05 K of white noise gives about 2e3 to 7e3 K/m^2 at r = 5 mm on the
        paper's board). The default because the product's temperatures come from a 320 x 256
        camera at about 1.3 mm per pixel with 0.05 K NETD: the cloud (about 1 mm spacing) holds
        no detail finer than a pixel, and finger traces (sigma 3 to 5 mm) are resolved at 5 mm.

        "adaptive" exp(-(d/h_w)^2) with h_w = min(c sqrt(n_basis / 6) dbar, h/a): the weight's
        scale follows the local point spacing, dbar the mean nearest-neighbour distance over the
        neighbourhood (c = ``adaptive_factor``; n_basis = 6 unknowns at degree 2, 15 at degree
        4, so that the footprint holds points in proportion to the unknowns), never wider than
        the fixed Gaussian, and widened where needed until the effective number of weighted
        points (sum w)^2 / sum w^2 reaches n_basis (at borders and in the gaps of sparse random
        clouds; on a full grid c = 1 already gives about 6 at degree 2), so that least squares
        never rests on fewer points than unknowns. The tangent plane is still estimated with the fixed Gaussian (a
        compact weight can leave too few effective points to define a normal). Costs one more
        k-d tree query (nearest neighbours of the neighbourhood's points: about 0.15 s on the
        40 401-point board). A dense cloud gets a
        compact stencil (on a full grid close to the 5-point central difference), a sparse one a
        wide one, so the smoothing bias follows the sampling instead of the radius: on the
        paper's noise-free board 1.3 (beta = 0.1) to 8.5 (full grid) times more accurate than
        the fixed Gaussian at r = 5 mm, degree 2, and below robust_laplacian at every beta, but
        it turns 0.05 K of noise into 2e4 to 2e5 K/m^2 (on dense clouds as much as a finger
        trace's peak). Use it for noise-free or pre-smoothed fields.

        "inverse_distance" ((d + d_nn)/h)^-p, d_nn the distance to the nearest other point: the
        d^-3 of the method notes; it still spreads its weight over the whole radius (on the board
        barely more accurate than the Gaussian, with 2 to 3 times its noise).
    weight_sharpness : float
        a of the Gaussian weight, default 2: a neighbour at the radius keeps weight
        e^-4 = 0.018, so the fit is local without a hard edge in its footprint. Also the cap
        h_w <= h/a of the adaptive weight.
    adaptive_factor : float
        c of the adaptive weight, default 1: at degree 2 the weight falls to 1/e one mean
        spacing away, so the nearest ring of neighbours (4 on a grid) carries the fit like a
        finite-difference stencil while the least squares still sees every neighbour (exactness
        is unaffected). Larger c trades accuracy for noise (on the full board, c = 1.2 at degree
        2: about half the noise, 1.5 times the error).
    weight_power : float
        p of the inverse-distance weight, default 3 (the d^-3 of the method notes).
    max_angular_gap_rad : float
        Largest allowed gap between tangent directions of the neighbours, default pi/2: wider
        means a quadrant of the tangent plane is empty and the fit extrapolates (board edges,
        holes). 2 pi disables the test.
    max_condition : float
        Rejection threshold on (max/min Cholesky pivot)^2 of the normal equations, a lower bound of
        their condition number. Default 1e10: well-spread neighbourhoods in scaled coordinates stay
        below 1e5 even at degree 4; above 1e10 the weights amplify rounding and noise.
    min_neighbours_factor : float
        A fit needs at least ceil(factor * number of unknowns) points, default 1.5 (9 for degree 2,
        23 for degree 4), so that least squares averages noise rather than interpolating it. The
        paper method needs ``ceil(factor * 2)`` per axis (two unknowns).
    degenerate_axis_tol : float
        Paper method: an axis is dropped when the RMS neighbour offset along it is below
        tol * h, or its 2x2 Gram determinant is below tol times its diagonal product. Default 1e-6.
    """

    weight: Literal["gaussian", "adaptive", "inverse_distance"] = "gaussian"
    weight_sharpness: float = 2.0
    adaptive_factor: float = 1.0
    weight_power: float = 3.0
    max_angular_gap_rad: float = math.pi / 2
    max_condition: float = 1e10
    min_neighbours_factor: float = 1.5
    degenerate_axis_tol: float = 1e-6

    def __post_init__(self) -> None:
        if self.weight not in ("gaussian", "adaptive", "inverse_distance"):
            raise ValueError(
                f"LaplacianConfig.weight must be 'gaussian', 'adaptive' or 'inverse_distance', got {self.weight!r}"
            )
        for name in ("weight_sharpness", "weight_power", "adaptive_factor", "max_condition"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"LaplacianConfig.{name} must be a positive number, got {v!r}")


@dataclass(frozen=True, eq=False)
class LaplacianStencil:
    """Precomputed Laplacian operator on a fixed cloud; apply it to any temperature frame.

    Attributes
    ----------
    matrix : scipy.sparse.csr_matrix, (M, N) float64
        Weights in K/m^2 per K; row r gives the Laplacian at cloud point ``rows[r]``. Rows of
        unresolvable points are zero.
    valid : (M,) bool
        Whether the Laplacian at ``rows[r]`` could be resolved.
    rows : (M,) int64
        Indices of the evaluated points in the cloud.
    n_points : int
        N, the size of the cloud the stencil was built on (length of the value vectors it takes).
    method, degree, radius, k
        How it was built (``radius`` in m, or ``k`` neighbours; the other is None).
    """

    matrix: sp.csr_matrix
    valid: np.ndarray
    rows: np.ndarray
    n_points: int
    method: str
    degree: int
    radius: float | None
    k: int | None

    def apply(self, values: np.ndarray) -> np.ndarray:
        """Laplacian (K/m^2) at ``rows`` of a temperature field, NaN at unresolvable points.

        Parameters
        ----------
        values : (N,) float
            Temperature of every cloud point (degrees C or K: only differences matter). A NaN value
            makes NaN every row whose neighbourhood contains it.

        Returns
        -------
        (M,) float64
        """
        u = np.asarray(values, dtype=np.float64)
        if u.shape != (self.n_points,):
            raise ValueError(
                f"LaplacianStencil.apply: values must have shape ({self.n_points},), got {u.shape}"
            )
        # scipy's CSR product: single-threaded but with no thread wake-up, it beat a parallel numba
        # loop on the shared 2-core machine (1 ms for 5k rows x 300 neighbours)
        out = np.asarray(self.matrix @ u, dtype=np.float64)
        out[~self.valid] = np.nan
        return out

    def __matmul__(self, values: np.ndarray) -> np.ndarray:
        return self.apply(values)


def _check_points(points: np.ndarray, where: str) -> np.ndarray:
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{where}: points must have shape (N, 3) in metres, got {p.shape}")
    if not np.issubdtype(p.dtype, np.number):
        raise ValueError(f"{where}: points must be numeric, got dtype {p.dtype}")
    p = np.ascontiguousarray(p, dtype=np.float64)
    if p.shape[0] == 0:
        raise ValueError(f"{where}: points is empty")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise ValueError(
            f"{where}: points has {int(bad.sum())} rows with NaN or inf (first at row "
            f"{int(np.argmax(bad))}); drop missing points before computing the Laplacian"
        )
    return p


def _neighbourhoods(
    points: np.ndarray, rows: np.ndarray, radius: float | None, k: int | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR neighbour lists of ``points[rows]`` and the per-row length scale h (m)."""
    from thermoteach_app.core.estimator._laplacian_kernels import radius_neighbours

    if k is None:
        assert radius is not None
        indptr, indices = radius_neighbours(points, np.ascontiguousarray(points[rows]), float(radius))
        return indptr, indices, np.full(rows.shape[0], float(radius))
    from scipy.spatial import cKDTree

    from thermoteach_app.core.estimator._laplacian_kernels import worker_count

    dist, idx = cKDTree(points).query(points[rows], k=k, workers=worker_count(rows.shape[0] * k))
    dist = dist.reshape(rows.shape[0], k)
    indices = np.ascontiguousarray(idx.reshape(rows.shape[0], k), dtype=np.int32).ravel()
    indptr = np.arange(rows.shape[0] + 1, dtype=np.int64) * k
    # h = farthest neighbour, so that the tangent coordinates stay in [-1, 1] as with a radius
    scale = np.maximum(dist[:, -1], np.finfo(float).tiny)
    return indptr, indices, scale


def _nearest_neighbour_distance(points: np.ndarray, needed: np.ndarray) -> np.ndarray:
    """(N,) distance (m) from each point listed in ``needed`` to its nearest other point.

    Entries of points not in ``needed`` are NaN (never read). Coincident points give 0.
    """
    from scipy.spatial import cKDTree

    mask = np.zeros(points.shape[0], dtype=bool)
    mask[needed] = True
    ids = np.flatnonzero(mask)
    out = np.full(points.shape[0], np.nan)
    if points.shape[0] < 2:
        out[ids] = np.inf
        return out
    from thermoteach_app.core.estimator._laplacian_kernels import worker_count

    dist, _ = cKDTree(points).query(points[ids], k=2, workers=worker_count(ids.size * 16))
    out[ids] = dist[:, 1]
    return out


def taylor_exponents(degree: int) -> np.ndarray:
    """Exponents (p, q) of the tangent Taylor basis s^p t^q / (p! q!) with p + q <= degree.

    Returns
    -------
    (n_basis, 2) int64; n_basis = 6 for degree 2, 10 for 3, 15 for 4.
    """
    return np.array([(p, tot - p) for tot in range(degree + 1) for p in range(tot, -1, -1)], dtype=np.int64)


def build_laplacian_stencil(
    points: np.ndarray,
    *,
    radius: float | None = None,
    k: int | None = None,
    method: Method = "gfdm",
    degree: int = 2,
    at: np.ndarray | None = None,
    config: LaplacianConfig | None = None,
) -> LaplacianStencil:
    """Build the Laplacian stencil of a cloud (geometry only; apply it to each temperature frame).

    Parameters
    ----------
    points : (N, 3) float
        Cloud in metres, any frame (the gfdm result does not depend on it). Must be finite.
    radius : float, optional
        Neighbourhood radius in m (the default, :data:`DEFAULT_RADIUS_M` = 5 mm, when neither
        ``radius`` nor ``k`` is given).
    k : int, optional
        Use the k nearest points (the point itself included) instead of a radius.
    method : {"gfdm", "paper"}
        ``"gfdm"``: tangent-plane weighted least squares (module docstring). ``"paper"``: Eq. 7-10
        read as follows. Per axis x (likewise y, z) and neighbour i: Eq. 7 gives the temperature
        difference "along x" as dU_i^x = (u_i - u_0) |dx_i| / |P0Pi| (the text takes norms, which
        loses the sign of the Laplacian; we keep the sign of u_i - u_0 and the magnitude of the
        direction cosine as written). Eq. 9 constrains A only by C1 = A.dx = 0 (C2 != 0), which
        leaves A free in as many dimensions as neighbours; we take the minimum-norm A with C1 = 0
        and C2 = A.(dx o dx)/2 = 1, i.e. A in span(dx, dx o dx). Eq. 10 then gives
        u_xx = 2 A.dU^x / A.(dx o dx) and the divergence is u_xx + u_yy + u_zz (Eq. 5). An axis
        along which the neighbours do not vary (dz = 0 on a flat board aligned with the axes:
        Eq. 10 divides by zero) is dropped from the sum; a point with no usable axis is NaN.
        Known consequences, which the tests assert: it does not reproduce an exact quadratic. On a
        regular grid u = x^2 + y^2 gives per axis 2 sum|dx|^3 d / sum dx^4 instead of 2 (10 to
        40 % high); on a random cloud u = 2 (x^2 + y^2) (true 8) gives a median of 9.0 and 5-95 %
        7.0 to 11.1 at r = 5 mm; and a gradient leaks in through |dx|/d (adding 100 K/m along x
        scatters the result by +-4000 K/m^2). Its result also changes when the same board is
        tilted, because the axis decomposition is tied to the coordinate frame. ``degree`` is ignored.
    degree : int
        Taylor degree of the gfdm fit, 2, 3 or 4.
    at : (M,) int, optional
        Indices of the points at which to evaluate (default: all N); the neighbourhoods still come
        from the whole cloud. Use it for a candidate region inside a large object.
    config : LaplacianConfig, optional
        Weights and rejection thresholds (documented defaults).

    Returns
    -------
    LaplacianStencil
        ``stencil @ values`` is the (M,) Laplacian in K/m^2, NaN where unresolvable.
    """
    where = "build_laplacian_stencil"
    cfg = config if config is not None else LaplacianConfig()
    p = _check_points(points, where)
    n = p.shape[0]
    if radius is not None and k is not None:
        raise ValueError(f"{where}: give radius or k, not both (got radius={radius}, k={k})")
    if k is None:
        radius = DEFAULT_RADIUS_M if radius is None else radius
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"{where}: radius must be a positive number of metres, got {radius}")
    elif isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= n:
        raise ValueError(f"{where}: k must be an integer in [1, N = {n}], got {k!r}")
    if method not in ("gfdm", "paper"):
        raise ValueError(f"{where}: method must be 'gfdm' or 'paper', got {method!r}")
    if method == "gfdm" and degree not in (2, 3, 4):
        raise ValueError(f"{where}: degree must be 2, 3 or 4, got {degree!r}")
    if at is None:
        rows = np.arange(n, dtype=np.int64)
    else:
        rows = np.asarray(at)
        if rows.ndim != 1 or not np.issubdtype(rows.dtype, np.integer):
            raise ValueError(f"{where}: at must be a 1-D integer index array, got {rows.dtype} {rows.shape}")
        if rows.size and (rows.min() < 0 or rows.max() >= n):
            raise ValueError(f"{where}: at has indices outside [0, {n})")
        rows = rows.astype(np.int64)

    indptr, indices, scale = _neighbourhoods(p, rows, radius, None if k is None else int(k))
    shape = (rows.shape[0], n)
    from thermoteach_app.core.estimator import _laplacian_kernels as kern

    if method == "gfdm":
        exps = taylor_exponents(degree)
        inv_fact = np.array([1.0 / (math.factorial(a) * math.factorial(b)) for a, b in exps])
        sel = np.array([1.0 if tuple(e) in ((2, 0), (0, 2)) else 0.0 for e in exps])
        min_nb = math.ceil(cfg.min_neighbours_factor * exps.shape[0])
        kind = {"gaussian": 0, "inverse_distance": 1, "adaptive": 2}[cfg.weight]
        nn = _nearest_neighbour_distance(p, indices) if kind == 2 else np.empty(0)
        data, valid = kern.gfdm_weights(
            p, rows, indptr, indices, scale, exps, inv_fact, sel, kind,
            cfg.weight_power if kind == 1 else cfg.weight_sharpness, nn, cfg.adaptive_factor,
            min_nb, cfg.max_angular_gap_rad, cfg.max_condition,
        )  # fmt: skip
        matrix = sp.csr_matrix((data, indices, indptr), shape=shape)
    else:
        min_nb = math.ceil(cfg.min_neighbours_factor * 2) + 1
        data, self_w, valid, _ = kern.paper_weights(
            p, rows, indptr, indices, scale, min_nb, cfg.degenerate_axis_tol
        )
        diag = sp.csr_matrix((self_w, (np.arange(rows.shape[0]), rows)), shape=shape)
        matrix = (sp.csr_matrix((data, indices, indptr), shape=shape) + diag).tocsr()
    return LaplacianStencil(
        matrix=matrix,
        valid=np.asarray(valid, dtype=bool),
        rows=rows,
        n_points=n,
        method=method,
        degree=degree,
        radius=None if k is not None else float(radius),
        k=None if k is None else int(k),
    )


def surface_laplacian(
    points: np.ndarray,
    values: np.ndarray,
    *,
    radius: float | None = None,
    k: int | None = None,
    method: Method = "gfdm",
    degree: int = 2,
    config: LaplacianConfig | None = None,
) -> np.ndarray:
    """Surface Laplacian of a temperature field sampled on a point cloud.

    Parameters
    ----------
    points : (N, 3) float
        Cloud in metres (any frame; the gfdm result is independent of it).
    values : (N,) float
        Temperature at each point (degrees C or K; the Laplacian is the same).
    radius, k, method, degree, config
        As in :func:`build_laplacian_stencil`; radius search with 5 mm by default.

    Returns
    -------
    (N,) float64
        Laplacian in K/m^2; NaN where a point cannot be resolved.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> xy = rng.uniform(0.0, 0.05, (4000, 2))
    >>> pts = np.c_[xy, np.zeros(4000)]
    >>> lap = surface_laplacian(pts, xy[:, 0] ** 2 + xy[:, 1] ** 2)  # exactly 4 K/m^2
    >>> bool(np.allclose(lap[np.isfinite(lap)], 4.0))
    True
    """
    p = _check_points(points, "surface_laplacian")
    u = np.asarray(values, dtype=np.float64)
    if u.shape != (p.shape[0],):
        raise ValueError(
            f"surface_laplacian: values must have shape ({p.shape[0]},) like points, got {u.shape}"
        )
    stencil = build_laplacian_stencil(p, radius=radius, k=k, method=method, degree=degree, config=config)
    return stencil @ u
