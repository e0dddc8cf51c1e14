"""Surface Laplacian: values against closed forms and analytic Gaussians."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from thermoteach_app.core import build_laplacian_stencil, surface_laplacian
from thermoteach_app.core.estimator import LaplacianConfig, LaplacianStencil

# Table 1 of the paper: (x, y) m, amplitude K, sigma m; bottom-left, middle, top-right as in Fig. 4
SOURCES = [(0.025, 0.025, 40.0, 0.01), (0.05, 0.05, 30.0, 0.005), (0.075, 0.075, 20.0, 0.001)]


def gaussians(xy: np.ndarray, sources=SOURCES) -> tuple[np.ndarray, np.ndarray]:
    """Temperature and its analytic Laplacian A exp(-r^2/2s^2) (r^2/s^4 - 2/s^2)."""
    u = np.zeros(len(xy))
    lap = np.zeros(len(xy))
    for cx, cy, amp, s in sources:
        r2 = (xy[:, 0] - cx) ** 2 + (xy[:, 1] - cy) ** 2
        e = amp * np.exp(-r2 / (2 * s * s))
        u += e
        lap += e * (r2 / s**4 - 2 / s**2)
    return u, lap


def board_xy(beta: float, seed: int = 0) -> np.ndarray:
    """The paper's 0.1 m board at 0.5 mm, randomly kept with probability beta."""
    g = np.arange(201) * 0.0005
    x, y = np.meshgrid(g, g, indexing="ij")
    xy = np.c_[x.ravel(), y.ravel()]
    return xy[np.random.default_rng(seed).random(len(xy)) < beta]


def flat(xy: np.ndarray) -> np.ndarray:
    return np.c_[xy, np.zeros(len(xy))]


def random_plane(n: int, size: float, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, size, (n, 2))


def quad_field(xy: np.ndarray) -> np.ndarray:
    x, y = xy[:, 0], xy[:, 1]
    return 3 * x**2 + y**2 + 5 * x * y + 10 * x - 7 * y + 22.0  # Laplacian 8 K/m^2


@pytest.mark.parametrize("degree", [2, 4])
def test_exact_quadratic_on_random_plane(degree):
    xy = random_plane(5000, 0.05, seed=1)
    lap = surface_laplacian(flat(xy), quad_field(xy), radius=0.004, degree=degree)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(lap[ok], 8.0, rtol=1e-6)


def test_inverse_distance_weights_are_exact_too():
    xy = random_plane(3000, 0.04, seed=12)
    cfg = LaplacianConfig(weight="inverse_distance")
    for degree in (2, 4):
        lap = surface_laplacian(flat(xy), quad_field(xy), radius=0.004, degree=degree, config=cfg)
        ok = np.isfinite(lap)
        assert ok.mean() > 0.9
        np.testing.assert_allclose(lap[ok], 8.0, rtol=1e-6)


def test_degree4_reproduces_quartic_exactly():
    xy = random_plane(5000, 0.05, seed=2)
    x, y = xy[:, 0], xy[:, 1]
    u = x**4 + x**2 * y**2 - 2 * y**3 + x * y
    truth = 12 * x**2 + 2 * y**2 + 2 * x**2 - 12 * y
    lap = surface_laplacian(flat(xy), u, radius=0.004, degree=4)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(lap[ok], truth[ok], rtol=1e-6, atol=1e-6 * np.abs(truth).max())
    # degree 2 cannot: its truncation error is visible
    lap2 = surface_laplacian(flat(xy), u, radius=0.004, degree=2)
    assert np.nanmax(np.abs(lap2 - truth)) > 1e-4 * np.abs(truth).max()


@pytest.fixture(scope="module")
def board():
    xy = board_xy(0.3, seed=3)
    xy = np.vstack([xy, [(cx, cy) for cx, cy, _, _ in SOURCES]])  # sample the source centres
    u, lap = gaussians(xy)
    return xy, u, lap


def _nearest(xy, c):
    return int(np.argmin(np.hypot(xy[:, 0] - c[0], xy[:, 1] - c[1])))


@pytest.mark.parametrize(("degree", "peak_tol", "mae_tol"), [(2, 0.20, 0.015), (4, 0.03, 0.002)])
def test_paper_board_gaussians_against_analytic(board, degree, peak_tol, mae_tol):
    xy, u, truth = board
    lap = surface_laplacian(flat(xy), u, radius=0.005, degree=degree)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.9
    # sources 1 and 2 (sigma 10 and 5 mm) are resolvable at r = 5 mm: peaks -8e5 and -2.4e6 K/m^2
    for cx, cy, amp, s in SOURCES[:2]:
        i = _nearest(xy, (cx, cy))
        assert truth[i] == pytest.approx(-2 * amp / s**2, rel=0.01)
        assert lap[i] == pytest.approx(truth[i], rel=peak_tol)
    # away from source 3 (sigma 1 mm, below the radius) the mean error is a small share of the peak
    far3 = np.hypot(xy[:, 0] - 0.075, xy[:, 1] - 0.075) > 0.01
    m = ok & far3
    assert np.abs(lap - truth)[m].mean() < mae_tol * 8e5


def test_unresolvable_source_is_smoothed_not_invented(board):
    # source 3 (sigma 1 mm, peak -4e7) lies below the 5 mm radius: the fit sees a smoothed bump
    xy, u, truth = board
    lap = surface_laplacian(flat(xy), u, radius=0.005, degree=2)
    i = _nearest(xy, SOURCES[2][:2])
    assert truth[i] == pytest.approx(-4e7, rel=0.05)
    assert lap[i] < 0 and abs(lap[i]) < 0.3 * abs(truth[i])


def test_rotation_invariance_in_3d():
    xy = random_plane(4000, 0.05, seed=4)
    u, _ = gaussians(xy, [(0.02, 0.03, 10.0, 0.006)])
    pts = flat(xy)
    rot = Rotation.from_euler("zyx", [0.7, -1.1, 2.3])
    moved = rot.apply(pts) + np.array([0.3, -1.2, 0.8])
    for degree in (2, 4):
        a = surface_laplacian(pts, u, radius=0.004, degree=degree)
        b = surface_laplacian(moved, u, radius=0.004, degree=degree)
        np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
        ok = np.isfinite(a)
        scale = np.abs(a[ok]).max()
        assert np.abs(a[ok] - b[ok]).max() < 1e-9 * scale


def test_cylinder_wrapped_board_matches_flat(board):
    # wrap the board's x onto a cylinder of radius R: arc length a = x, so the field's
    # Laplace-Beltrami equals the flat Laplacian in (a, y)
    xy, u, truth = board
    radius_cyl = 0.05  # the 0.1 m board spans 2 rad (115 degrees)
    a = xy[:, 0]
    pts = np.c_[radius_cyl * np.sin(a / radius_cyl), xy[:, 1], radius_cyl * (1 - np.cos(a / radius_cyl))]
    for degree in (2, 4):
        lap_flat = surface_laplacian(flat(xy), u, radius=0.005, degree=degree)
        lap_cyl = surface_laplacian(pts, u, radius=0.005, degree=degree)
        ok = np.isfinite(lap_flat) & np.isfinite(lap_cyl)
        assert ok.mean() > 0.9
        far3 = np.hypot(xy[:, 0] - 0.075, xy[:, 1] - 0.075) > 0.01
        m = ok & far3
        err_flat = np.abs(lap_flat - truth)[m].mean()
        err_cyl = np.abs(lap_cyl - truth)[m].mean()
        assert err_cyl == pytest.approx(err_flat, rel=0.05)
        # pointwise the two agree far better than the fit's own error
        assert np.abs(lap_cyl - lap_flat)[m].mean() < 0.2 * err_flat


def test_cylinder_quadratic_in_arc_length_is_exact():
    # u = a^2 + y^2 on the cylinder: Laplace-Beltrami is exactly 4; the tangent-plane fit
    # sees u as a function of the projected coordinates, which differ from (a, y) at third order
    rng = np.random.default_rng(5)
    a = rng.uniform(0, 0.06, 6000)
    y = rng.uniform(0, 0.06, 6000)
    rc = 0.1
    pts = np.c_[rc * np.sin(a / rc), y, rc * (1 - np.cos(a / rc))]
    u = (a - 0.03) ** 2 + (y - 0.03) ** 2
    lap = surface_laplacian(pts, u, radius=0.004, degree=4)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.9
    # The PCA plane is parallel to the tangent plane at the neighbourhood's centroid, not at p0;
    # the first-order metric correction (slope x curvature x gradient) keeps the error at the
    # O((r/R)^4) truncation level even at the edges, where the centroid is r/2 away from p0
    # (without it: 5e-4 inside, 2e-3 at the edges).
    np.testing.assert_allclose(lap[ok], 4.0, rtol=2e-4)
    inner = ok & (np.abs(a - 0.03) < 0.026) & (np.abs(y - 0.03) < 0.026)
    np.testing.assert_allclose(lap[inner], 4.0, rtol=5e-5)


@pytest.mark.parametrize(("degree", "max_rel"), [(2, 6e-3), (4, 5e-4)])
def test_sphere_coordinate_function(degree, max_rel):
    # on a sphere of radius R the coordinate x is an eigenfunction: Laplace-Beltrami x = -2 x / R^2
    rng = np.random.default_rng(11)
    v = rng.normal(size=(20000, 3))
    radius_s = 0.05
    pts = radius_s * v / np.linalg.norm(v, axis=1)[:, None]
    lap = surface_laplacian(pts, pts[:, 0], radius=0.006, degree=degree)
    assert np.isfinite(lap).all()  # a closed surface has no edge
    truth = -2 * pts[:, 0] / radius_s**2
    assert np.abs(lap - truth).max() < max_rel * np.abs(truth).max()


def test_nan_for_too_few_neighbours_and_empty_quadrant():
    xy = random_plane(3000, 0.04, seed=6)
    lone = np.array([[0.2, 0.2]])  # 160 mm away from everything
    # a point at the corner of the square sees neighbours only in one quadrant
    corner = np.array([[0.0, 0.0]])
    pts = flat(np.vstack([xy, lone, corner]))
    u = quad_field(pts[:, :2])
    lap = surface_laplacian(pts, u, radius=0.004)
    assert np.isnan(lap[-2])
    assert np.isnan(lap[-1])
    interior = (np.abs(xy - 0.02) < 0.015).all(axis=1)
    assert np.isfinite(lap[:-2][interior]).all()
    # half-disc: a point on the straight edge has an empty half plane of directions
    st = build_laplacian_stencil(pts, radius=0.004)
    assert not st.valid[-1] and not st.valid[-2]
    assert np.isnan(st.apply(u)[-1])


def test_stencil_product_equals_direct_call_and_subset_rows(board):
    xy, u, _ = board
    pts = flat(xy)
    st = build_laplacian_stencil(pts, radius=0.006, degree=4)
    assert isinstance(st, LaplacianStencil)
    assert st.matrix.shape == (len(xy), len(xy))
    for field in (u, quad_field(xy), np.sin(300 * xy[:, 0]) * 2.0):
        direct = surface_laplacian(pts, field, radius=0.006, degree=4)
        via = st @ field
        np.testing.assert_array_equal(np.isnan(direct), np.isnan(via))
        np.testing.assert_allclose(via, direct, rtol=1e-12, atol=1e-12 * np.nanmax(np.abs(direct)))
        # the raw sparse product agrees on valid rows
        raw = st.matrix @ field
        np.testing.assert_allclose(raw[st.valid], direct[st.valid], rtol=1e-10, atol=1e-6)
    # a candidate region inside the cloud: same rows, neighbours from the whole cloud
    at = np.flatnonzero(np.hypot(xy[:, 0] - 0.05, xy[:, 1] - 0.05) < 0.01)
    sub = build_laplacian_stencil(pts, radius=0.006, degree=4, at=at)
    assert sub.matrix.shape == (len(at), len(xy))
    np.testing.assert_allclose(sub @ u, (st @ u)[at], rtol=1e-12)


@pytest.mark.parametrize(("degree", "k"), [(2, 40), (4, 80)])
def test_knn_mode_exact_quadratic(degree, k):
    xy = random_plane(4000, 0.05, seed=7)
    lap = surface_laplacian(flat(xy), quad_field(xy), k=k, degree=degree)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(lap[ok], 8.0, rtol=1e-6)
    st = build_laplacian_stencil(flat(xy), k=k, degree=degree)
    assert st.k == k and st.radius is None
    assert np.all(np.diff(st.matrix.indptr) == k)


def _grid(n: int, h: float) -> np.ndarray:
    g = np.arange(n) * h
    x, y = np.meshgrid(g, g, indexing="ij")
    return np.c_[x.ravel(), y.ravel()]


def test_paper_method_on_grid_matches_its_closed_form():
    # On a regular grid the neighbourhood is symmetric, so for u = x^2 + y^2 the reading in the
    # docstring gives per axis 2 * sum|dx|^3 d / sum dx^4 (d the neighbour distance) instead of 2:
    # an overestimate, not the true Laplacian 4.
    h, r = 0.0005, 0.00325  # no grid point at exactly r: ties would break the symmetry
    xy = _grid(61, h)
    pts = flat(xy)
    u = xy[:, 0] ** 2 + xy[:, 1] ** 2
    lap = surface_laplacian(pts, u, radius=r, method="paper")
    off = _grid(13, h) - 6 * h
    d = np.hypot(off[:, 0], off[:, 1])
    keep = (d <= r + 1e-12) & (d > 0)
    dx, dy, d = off[keep, 0], off[keep, 1], d[keep]
    expected = 2 * (np.sum(np.abs(dx) ** 3 * d) / np.sum(dx**4) + np.sum(np.abs(dy) ** 3 * d) / np.sum(dy**4))
    centre = np.flatnonzero((np.abs(xy - 0.015) < 0.008).all(axis=1))
    np.testing.assert_allclose(lap[centre], expected, rtol=1e-8)
    assert 4.4 < expected < 5.6  # 10 to 40 % too high


def test_paper_method_is_not_exact_and_depends_on_orientation():
    xy = random_plane(5000, 0.05, seed=8)
    pts = flat(xy)
    u = 2 * (xy[:, 0] - 0.025) ** 2 + 2 * (xy[:, 1] - 0.025) ** 2  # Laplacian 8
    lap = surface_laplacian(pts, u, radius=0.005, method="paper")
    inner = (np.abs(xy - 0.025) < 0.015).all(axis=1)
    vals = lap[inner]
    assert np.isfinite(vals).all()  # the z axis (dz = 0) is dropped, x and y remain
    rel = np.abs(vals - 8.0) / 8.0
    assert np.median(vals) == pytest.approx(8.0, rel=0.3)  # right order of magnitude
    assert np.percentile(rel, 90) > 0.1  # but individual points scatter widely: not exact
    # a first-order term leaks in through |dx| / d: 100 K/m of gradient swamps the true 8 K/m^2
    grad = surface_laplacian(pts, u + 100.0 * xy[:, 0], radius=0.005, method="paper")[inner]
    assert np.percentile(np.abs(grad - 8.0), 90) > 100.0
    np.testing.assert_allclose(
        surface_laplacian(pts, u + 100.0 * xy[:, 0], radius=0.005)[inner], 8.0, rtol=1e-6
    )
    tilted = Rotation.from_euler("x", 30, degrees=True).apply(pts)
    lap_t = surface_laplacian(tilted, u, radius=0.005, method="paper")
    assert np.nanmax(np.abs(lap_t[inner] - vals)) > 0.05 * 8.0
    # gfdm on the same data is exact, tilted or not
    np.testing.assert_allclose(surface_laplacian(tilted, u, radius=0.005)[inner], 8.0, rtol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"points": np.zeros((10, 2)), "values": np.zeros(10)}, r"points must have shape \(N, 3\)"),
        ({"points": np.zeros((10, 3)), "values": np.zeros(9)}, r"values must have shape \(10,\)"),
        ({"points": np.array([[0, 0, 0], [np.nan, 0, 0]]), "values": np.zeros(2)}, "NaN or inf"),
        ({"points": np.zeros((10, 3)), "values": np.zeros(10), "radius": -1.0}, "radius must be a positive"),
        ({"points": np.zeros((10, 3)), "values": np.zeros(10), "radius": 0.01, "k": 5}, "not both"),
        ({"points": np.zeros((10, 3)), "values": np.zeros(10), "k": 11}, "k must be an integer"),
        ({"points": np.zeros((10, 3)), "values": np.zeros(10), "method": "fem"}, "method must be"),
        ({"points": np.zeros((10, 3)), "values": np.zeros(10), "degree": 5}, "degree must be"),
    ],
)
def test_bad_input_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        surface_laplacian(**kwargs)


def test_stencil_apply_checks_length():
    xy = random_plane(500, 0.02, seed=9)
    st = build_laplacian_stencil(flat(xy), radius=0.004)
    with pytest.raises(ValueError, match=r"values must have shape \(500,\)"):
        st.apply(np.zeros(499))


ADAPTIVE = LaplacianConfig(weight="adaptive")


@pytest.mark.parametrize("degree", [2, 4])
def test_adaptive_weights_exact_quadratic_and_rotation_invariant(degree):
    xy = random_plane(4000, 0.04, seed=13)
    pts = flat(xy)
    moved = Rotation.from_euler("zyx", [0.4, 1.0, -0.6]).apply(pts) + np.array([0.2, -0.1, 0.9])
    a = surface_laplacian(pts, quad_field(xy), radius=0.004, degree=degree, config=ADAPTIVE)
    b = surface_laplacian(moved, quad_field(xy), radius=0.004, degree=degree, config=ADAPTIVE)
    ok = np.isfinite(a)
    assert ok.mean() > 0.9
    np.testing.assert_array_equal(ok, np.isfinite(b))
    np.testing.assert_allclose(a[ok], 8.0, rtol=1e-6)
    np.testing.assert_allclose(b[ok], 8.0, rtol=1e-6)


@pytest.mark.parametrize("degree", [2, 4])
def test_adaptive_weights_exact_in_knn_mode_near_borders(degree):
    # k = 40 on a random cloud: border points have one-sided, compact footprints; the floor on the
    # effective number of weighted points keeps the fit exact there too
    xy = random_plane(4000, 0.04, seed=3)
    lap = surface_laplacian(flat(xy), quad_field(xy), k=40, degree=degree, config=ADAPTIVE)
    ok = np.isfinite(lap)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(lap[ok], 8.0, rtol=1e-6)


def test_adaptive_weights_on_full_grid_reproduce_central_difference():
    # full 0.5 mm grid, a Gaussian of sigma 2 mm (peak Laplacian -5e6 K/m^2) at r = 5 mm: the
    # fixed Gaussian weight smooths it (over half the peak lost); the adaptive weight's compact
    # stencil follows the 5-point central difference and degree 4 the analytic Laplacian
    step = 0.0005
    g = np.arange(81) * step
    x, y = np.meshgrid(g, g, indexing="ij")
    u, truth = gaussians(np.c_[x.ravel(), y.ravel()], [(0.02, 0.02, 10.0, 0.002)])
    ug = u.reshape(x.shape)
    cd = np.full(x.shape, np.nan)
    cd[1:-1, 1:-1] = (
        ug[2:, 1:-1] + ug[:-2, 1:-1] + ug[1:-1, 2:] + ug[1:-1, :-2] - 4 * ug[1:-1, 1:-1]
    ) / step**2
    cd = cd.ravel()
    inner = ((np.abs(x - 0.02) < 0.014) & (np.abs(y - 0.02) < 0.014)).ravel()
    pts = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    peak = 5e6
    fixed = surface_laplacian(pts, u, radius=0.005, degree=2)
    compact = surface_laplacian(pts, u, radius=0.005, degree=2, config=ADAPTIVE)
    assert np.all(np.isfinite(compact[inner]))
    assert np.abs(fixed - cd)[inner].max() > 0.5 * peak
    assert np.abs(compact - cd)[inner].max() < 0.05 * peak
    assert np.abs(compact - cd)[inner].mean() < 0.002 * peak
    fixed4 = surface_laplacian(pts, u, radius=0.005, degree=4)
    compact4 = surface_laplacian(pts, u, radius=0.005, degree=4, config=ADAPTIVE)
    assert np.abs(fixed4 - truth)[inner].max() > 0.2 * peak
    assert np.abs(compact4 - truth)[inner].max() < 0.03 * peak


def test_adaptive_weight_scale_follows_density():
    # same field, same radius: the sparser cloud gets the wider (smoother) stencil, the dense one
    # the compact one; noise amplification (sum of squared weights) ranks the other way
    rng = np.random.default_rng(14)
    dense = rng.uniform(0, 0.03, (12000, 2))
    sparse = dense[:1500]
    centre = np.array([[0.015, 0.015]])
    norms = []
    for xy in (dense, sparse):
        xy = np.vstack([centre, xy])
        st = build_laplacian_stencil(flat(xy), radius=0.005, at=np.array([0]), config=ADAPTIVE)
        fixed = build_laplacian_stencil(flat(xy), radius=0.005, at=np.array([0]))
        assert st.valid[0] and fixed.valid[0]
        norms.append(np.sqrt((st.matrix.data**2).sum()) / np.sqrt((fixed.matrix.data**2).sum()))
    # relative to the fixed Gaussian on the same cloud, the dense cloud's stencil is far noisier
    assert norms[0] > 3 * norms[1] > 3


def test_bounded_numba_threads_give_the_same_stencil():
    import numba

    xy = random_plane(4000, 0.03, seed=15)  # about 300 neighbours per point: the parallel path
    u, _ = gaussians(xy, [(0.015, 0.015, 10.0, 0.004)])
    ref = build_laplacian_stencil(flat(xy), radius=0.004, degree=4)
    assert ref.matrix.nnz > 200_000
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = build_laplacian_stencil(flat(xy), radius=0.004, degree=4)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(ref.valid, one.valid)
    np.testing.assert_allclose(one @ u, ref @ u, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"weight": "cubic"}, "weight must be"), ({"adaptive_factor": 0.0}, "adaptive_factor must be")],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LaplacianConfig(**kwargs)
