"""Compiled (numba) kernels behind :mod:`thermoteach_app.core.estimator.laplacian`.

Private module, imported lazily by ``laplacian.py`` so that importing ``thermoteach_app.core`` does
not pay numba's import cost. Every kernel works on a neighbourhood list in CSR form: the neighbours
of query row ``r`` are ``indices[indptr[r]:indptr[r + 1]]`` (indices into ``points``).
Compiled functions are cached on disk (``cache=True``), so only the first run on a machine compiles.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# ---------------------------------------------------------------------------------------------
# Radius neighbour search on a uniform cell grid (cell edge = radius, so the 27 cells around a
# query's cell hold every neighbour). Two passes (count, fill) make the CSR output without Python
# lists, which is where scipy's query_ball_point spends most of its time at ~300 neighbours/point.
# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _cell_coords(p: np.ndarray, lo: np.ndarray, inv_cell: float, dims: np.ndarray) -> tuple:
    cx = min(max(int(math.floor((p[0] - lo[0]) * inv_cell)), 0), dims[0] - 1)
    cy = min(max(int(math.floor((p[1] - lo[1]) * inv_cell)), 0), dims[1] - 1)
    cz = min(max(int(math.floor((p[2] - lo[2]) * inv_cell)), 0), dims[2] - 1)
    return cx, cy, cz


@nb.njit(cache=True)
def _build_grid(points: np.ndarray, radius: float) -> tuple:
    n = points.shape[0]
    lo = np.empty(3)
    dims = np.empty(3, dtype=np.int64)
    inv_cell = 1.0 / radius
    for a in range(3):
        lo[a] = points[:, a].min()
        dims[a] = int(math.floor((points[:, a].max() - lo[a]) * inv_cell)) + 1
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        cx, cy, cz = _cell_coords(points[i], lo, inv_cell, dims)
        keys[i] = cx + dims[0] * (cy + dims[1] * cz)
    order = np.argsort(keys, kind="mergesort")
    skeys = keys[order]
    # unique keys and the start of each cell's run in the sorted order
    n_unique = 1
    for i in range(1, n):
        if skeys[i] != skeys[i - 1]:
            n_unique += 1
    ukeys = np.empty(n_unique, dtype=np.int64)
    starts = np.empty(n_unique + 1, dtype=np.int64)
    ukeys[0] = skeys[0]
    starts[0] = 0
    u = 1
    for i in range(1, n):
        if skeys[i] != skeys[i - 1]:
            ukeys[u] = skeys[i]
            starts[u] = i
            u += 1
    starts[n_unique] = n
    sorted_points = np.ascontiguousarray(points[order])
    return lo, dims, inv_cell, order, ukeys, starts, sorted_points


@nb.njit(cache=True)
def _scan(q, lo, dims, inv_cell, ukeys, starts, sorted_points, order, r2, out, pos) -> int:
    """Visit the 27 cells around ``q``; write neighbour ids to ``out[pos:]`` if out is non-empty."""
    cx, cy, cz = _cell_coords(q, lo, inv_cell, dims)
    count = 0
    fill = out.shape[0] > 0
    for dz in range(-1, 2):
        z = cz + dz
        if z < 0 or z >= dims[2]:
            continue
        for dy in range(-1, 2):
            y = cy + dy
            if y < 0 or y >= dims[1]:
                continue
            for dx in range(-1, 2):
                x = cx + dx
                if x < 0 or x >= dims[0]:
                    continue
                key = x + dims[0] * (y + dims[1] * z)
                c = np.searchsorted(ukeys, key)
                if c >= ukeys.shape[0] or ukeys[c] != key:
                    continue
                for j in range(starts[c], starts[c + 1]):
                    ex = sorted_points[j, 0] - q[0]
                    ey = sorted_points[j, 1] - q[1]
                    ez = sorted_points[j, 2] - q[2]
                    if ex * ex + ey * ey + ez * ez <= r2:
                        if fill:
                            out[pos + count] = order[j]
                        count += 1
    return count


SERIAL_MAX_PAIRS = 200_000
"""Below this many (query, neighbour) pairs the kernels run on one thread: waking numba's thread
pool costs milliseconds on a loaded machine, more than the work of a small candidate region."""


def worker_count(n_pairs: int) -> int:
    """Threads for a job of ``n_pairs`` (query, neighbour) pairs.

    1 below :data:`SERIAL_MAX_PAIRS`, else numba's current thread count, so that
    ``numba.set_num_threads`` (or the environment variable NUMBA_NUM_THREADS) bounds every kernel
    and the scipy queries alike.
    """
    return 1 if n_pairs < SERIAL_MAX_PAIRS else int(nb.get_num_threads())


@nb.njit(parallel=True, cache=True)
def _radius_parallel(points: np.ndarray, queries: np.ndarray, radius: float) -> tuple:
    lo, dims, inv_cell, order, ukeys, starts, sorted_points = _build_grid(points, radius)
    m = queries.shape[0]
    r2 = radius * radius
    counts = np.empty(m, dtype=np.int64)
    empty = np.empty(0, dtype=np.int32)
    for r in nb.prange(m):
        counts[r] = _scan(queries[r], lo, dims, inv_cell, ukeys, starts, sorted_points, order, r2, empty, 0)
    indptr = np.zeros(m + 1, dtype=np.int64)
    for r in range(m):
        indptr[r + 1] = indptr[r] + counts[r]
    indices = np.empty(indptr[m], dtype=np.int32)
    for r in nb.prange(m):
        _scan(queries[r], lo, dims, inv_cell, ukeys, starts, sorted_points, order, r2, indices, indptr[r])
    return indptr, indices


@nb.njit(cache=True)
def _radius_serial(points: np.ndarray, queries: np.ndarray, radius: float) -> tuple:
    lo, dims, inv_cell, order, ukeys, starts, sorted_points = _build_grid(points, radius)
    m = queries.shape[0]
    r2 = radius * radius
    indptr = np.zeros(m + 1, dtype=np.int64)
    empty = np.empty(0, dtype=np.int32)
    for r in range(m):
        indptr[r + 1] = indptr[r] + _scan(
            queries[r], lo, dims, inv_cell, ukeys, starts, sorted_points, order, r2, empty, 0
        )
    indices = np.empty(indptr[m], dtype=np.int32)
    for r in range(m):
        _scan(queries[r], lo, dims, inv_cell, ukeys, starts, sorted_points, order, r2, indices, indptr[r])
    return indptr, indices


def radius_neighbours(points: np.ndarray, queries: np.ndarray, radius: float) -> tuple:
    """CSR lists of the points within ``radius`` (inclusive) of each query, query itself included."""
    if queries.shape[0] * 64 < SERIAL_MAX_PAIRS or nb.get_num_threads() == 1:
        return _radius_serial(points, queries, radius)
    return _radius_parallel(points, queries, radius)


# ---------------------------------------------------------------------------------------------
# Tangent-plane GFDM: weighted least-squares Taylor fit, stencil weights per neighbour.
# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _cholesky_factor(a: np.ndarray, max_condition: float) -> tuple:
    """Lower Cholesky factor of SPD ``a``; ok = False if not SPD or (diag ratio)^2 > max_condition."""
    n = a.shape[0]
    lmat = np.zeros((n, n))
    dmax = 0.0
    dmin = np.inf
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= lmat[j, k] * lmat[j, k]
        if not s > 0.0:
            return lmat, False
        ljj = math.sqrt(s)
        lmat[j, j] = ljj
        dmax = max(dmax, ljj)
        dmin = min(dmin, ljj)
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= lmat[i, k] * lmat[j, k]
            lmat[i, j] = s / ljj
    return lmat, (dmax / dmin) ** 2 <= max_condition


@nb.njit(cache=True)
def _cholesky_apply(lmat: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve L L^T x = b with the factor of :func:`_cholesky_factor`."""
    n = lmat.shape[0]
    y = np.empty(n)
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= lmat[i, k] * y[k]
        y[i] = s / lmat[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= lmat[k, i] * x[k]
        x[i] = s / lmat[i, i]
    return x


@nb.njit(cache=True, fastmath=True)
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """sum(a * b); fastmath lets LLVM vectorise the reduction (reassociation only)."""
    acc = 0.0
    for j in range(a.shape[0]):
        acc += a[j] * b[j]
    return acc


@nb.njit(cache=True)
def _raw_moments_high(
    s: np.ndarray, t: np.ndarray, w: np.ndarray, wz: np.ndarray, raw: np.ndarray, rawz: np.ndarray, deg: int
) -> tuple:
    """raw[a, b] = sum w s^a t^b (a + b <= 2 deg), rawz[a, b] = sum w z s^a t^b (a + b <= deg).

    Degree 3 and 4: power tables (rows: exponent, columns: neighbours), then one contiguous dot
    product per moment (45 + 15 at degree 4), which vectorises, instead of a scalar update of
    the moment table per neighbour. Returns the tables (w s^a, t^b) for the stencil evaluation.
    """
    n = s.shape[0]
    d2 = 2 * deg
    ws = np.empty((d2 + 1, n))  # w s^a
    zs = np.empty((deg + 1, n))  # w z s^a
    tp = np.empty((d2 + 1, n))  # t^b
    for j in range(n):
        ws[0, j] = w[j]
        zs[0, j] = wz[j]
        tp[0, j] = 1.0
    for a in range(1, d2 + 1):
        for j in range(n):
            ws[a, j] = ws[a - 1, j] * s[j]
            tp[a, j] = tp[a - 1, j] * t[j]
    for a in range(1, deg + 1):
        for j in range(n):
            zs[a, j] = zs[a - 1, j] * s[j]
    for a in range(d2 + 1):
        for b in range(d2 + 1 - a):
            raw[a, b] = _dot(ws[a], tp[b])
    for a in range(deg + 1):
        for b in range(deg + 1 - a):
            rawz[a, b] = _dot(zs[a], tp[b])
    return ws, tp


@nb.njit(cache=True, fastmath=True)
def _axpy_prod(out: np.ndarray, k: float, x: np.ndarray, y: np.ndarray) -> None:
    """Out += k x y elementwise (vectorised)."""
    for j in range(out.shape[0]):
        out[j] += k * x[j] * y[j]


_GAP_BINS = 64
_TAN_22_5 = math.tan(math.pi / 8)
_TAN_67_5 = math.tan(3 * math.pi / 8)


@nb.njit(cache=True)
def _all_16_sectors_filled(s: np.ndarray, t: np.ndarray, tiny: float) -> bool:
    """Whether every 22.5-degree sector around p0 holds a neighbour: then no gap reaches 45 degrees.

    Comparisons only (no atan2); most interior points pass and skip the exact gap computation.
    """
    filled = 0
    for j in range(s.shape[0]):
        x = s[j]
        y = t[j]
        ax = abs(x)
        ay = abs(y)
        if ax + ay <= tiny:
            continue
        if ay < ax * _TAN_22_5:
            sub = 0
        elif ay < ax:
            sub = 1
        elif ay < ax * _TAN_67_5:
            sub = 2
        else:
            sub = 3
        # mirror the sub-sector so that the 16 sectors run counter-clockwise from +s
        if x >= 0.0 and y >= 0.0:
            sec = sub
        elif x < 0.0 and y >= 0.0:
            sec = 7 - sub
        elif x < 0.0:
            sec = 8 + sub
        else:
            sec = 15 - sub
        filled |= 1 << sec
        if filled == 0xFFFF:
            return True
    return False


@nb.njit(cache=True)
def _max_angular_gap(s: np.ndarray, t: np.ndarray, tiny: float) -> float:
    """Largest gap (rad) between the directions atan2(t, s), exact for gaps wider than 2 pi / 64.

    Binned instead of sorted (O(n)): a gap wider than one bin runs between the last angle of a
    non-empty bin and the first angle of the next non-empty bin.
    """
    nbins = _GAP_BINS
    lo = np.full(nbins, np.inf)
    hi = np.full(nbins, -np.inf)
    width = 2.0 * math.pi / nbins
    m = 0
    for j in range(s.shape[0]):
        if s[j] * s[j] + t[j] * t[j] > tiny * tiny:
            a = math.atan2(t[j], s[j]) + math.pi
            b = min(int(a / width), nbins - 1)
            lo[b] = min(lo[b], a)
            hi[b] = max(hi[b], a)
            m += 1
    if m < 2:
        return 2.0 * math.pi
    first = -1
    prev_hi = 0.0
    gap = 0.0
    for b in range(nbins):
        if lo[b] == np.inf:
            continue
        if first < 0:
            first = b
        else:
            gap = max(gap, lo[b] - prev_hi)
        prev_hi = hi[b]
    return max(gap, lo[first] + 2.0 * math.pi - prev_hi)


@nb.njit(cache=True)
def _raw_moments_deg2(
    s: np.ndarray, t: np.ndarray, w: np.ndarray, wz: np.ndarray, raw: np.ndarray, rawz: np.ndarray
) -> None:
    """raw[a, b] = sum w s^a t^b (a + b <= 4), rawz[a, b] = sum w z s^a t^b (a + b <= 2), unrolled.

    The hot loop at degree 2.
    """
    m00 = m10 = m01 = m20 = m11 = m02 = m30 = m21 = m12 = m03 = 0.0
    m40 = m31 = m22 = m13 = m04 = 0.0
    z00 = z10 = z01 = z20 = z11 = z02 = 0.0
    for j in range(s.shape[0]):
        x = s[j]
        y = t[j]
        wj = w[j]
        h = wz[j]
        z00 += h
        z10 += h * x
        z01 += h * y
        z20 += h * x * x
        z11 += h * x * y
        z02 += h * y * y
        wx = wj * x
        wy = wj * y
        wxx = wx * x
        wxy = wx * y
        wyy = wy * y
        m00 += wj
        m10 += wx
        m01 += wy
        m20 += wxx
        m11 += wxy
        m02 += wyy
        m30 += wxx * x
        m21 += wxx * y
        m12 += wxy * y
        m03 += wyy * y
        m40 += wxx * x * x
        m31 += wxx * x * y
        m22 += wxx * y * y
        m13 += wxy * y * y
        m04 += wyy * y * y
    raw[0, 0] = m00
    raw[1, 0] = m10
    raw[0, 1] = m01
    raw[2, 0] = m20
    raw[1, 1] = m11
    raw[0, 2] = m02
    raw[3, 0] = m30
    raw[2, 1] = m21
    raw[1, 2] = m12
    raw[0, 3] = m03
    raw[4, 0] = m40
    raw[3, 1] = m31
    raw[2, 2] = m22
    raw[1, 3] = m13
    raw[0, 4] = m04
    rawz[0, 0] = z00
    rawz[1, 0] = z10
    rawz[0, 1] = z01
    rawz[2, 0] = z20
    rawz[1, 1] = z11
    rawz[0, 2] = z02


@nb.njit(cache=True)
def _basis_layout(exps: np.ndarray) -> tuple:
    """Degree, 2 x degree, and the positions of the s, t, s^2/2 and t^2/2 terms in the basis."""
    nbasis = exps.shape[0]
    deg = 0
    for c in range(nbasis):
        deg = max(deg, exps[c, 0] + exps[c, 1])
    i_s = i_t = i_ss = i_tt = 0
    for c in range(nbasis):
        if exps[c, 0] == 1 and exps[c, 1] == 0:
            i_s = c
        elif exps[c, 0] == 0 and exps[c, 1] == 1:
            i_t = c
        elif exps[c, 0] == 2 and exps[c, 1] == 0:
            i_ss = c
        elif exps[c, 0] == 0 and exps[c, 1] == 2:
            i_tt = c
    return deg, 2 * deg, i_s, i_t, i_ss, i_tt


@nb.njit(cache=True)
def _gfdm_row(
    r: int,
    points: np.ndarray,
    rows: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    scale: np.ndarray,
    exps: np.ndarray,
    inv_fact: np.ndarray,
    lap_sel: np.ndarray,
    weight_kind: int,
    weight_param: float,
    nn_dist: np.ndarray,
    adaptive_factor: float,
    min_neighbours: int,
    max_gap: float,
    max_condition: float,
    data: np.ndarray,
) -> bool:
    """Fill ``data`` for the neighbours of row ``r``; False if the point is unresolvable."""
    nbasis = exps.shape[0]
    deg, d2max, i_s, i_t, i_ss, i_tt = _basis_layout(exps)
    wpar = weight_param
    a0 = indptr[r]
    n = indptr[r + 1] - a0
    if n < min_neighbours:
        return False
    h = scale[r]
    inv_h = 1.0 / h
    p0 = points[rows[r]]
    dd = np.empty((n, 3))
    w = np.empty(n)
    j_self = 0  # p0 itself (the nearest entry): it absorbs the rounding of sum(weights) = 0
    wsum = 0.0
    m1 = np.zeros(3)
    m2 = np.zeros((3, 3))
    for j in range(n):
        q = points[indices[a0 + j]]
        ex = (q[0] - p0[0]) * inv_h
        ey = (q[1] - p0[1]) * inv_h
        ez = (q[2] - p0[2]) * inv_h
        dd[j, 0] = ex
        dd[j, 1] = ey
        dd[j, 2] = ez
        w[j] = ex * ex + ey * ey + ez * ez  # squared scaled distance for now
        if w[j] < w[j_self]:
            j_self = j
    ag2 = wpar * wpar  # Gaussian of the tangent-plane (PCA) estimate: kinds 0 and 2
    if weight_kind == 2:
        # adaptive Gaussian: scale h_w = c sqrt(n_basis / 6) x (mean nearest-neighbour distance
        # over the neighbourhood), at most the fixed Gaussian's h / a: the weight's footprint
        # holds a number of points proportional to the unknowns (c per 6, degree 2). The tangent plane still comes from
        # the fixed Gaussian: a compact weight can leave few, nearly collinear effective points,
        # whose covariance does not define a normal.
        dbar = 0.0
        for j in range(n):
            dbar += nn_dist[indices[a0 + j]]
        cap = 1.0 / wpar
        hw = min(adaptive_factor * math.sqrt(nbasis / 6.0) * dbar / n * inv_h, cap)
        if not hw > 0.0:
            return False
        # floor: widen (by 1.2 per step) until the effective number of weighted points
        # (sum w)^2 / sum w^2 reaches the number of unknowns; on a full grid it already does
        # (about 6 at degree 2), at borders and in gaps of random clouds this keeps the fit
        # from resting on too few points (lost digits, noise)
        for _ in range(32):
            inv_hw2 = 1.0 / (hw * hw)
            sw = 0.0
            sw2 = 0.0
            for j in range(n):
                e = math.exp(-inv_hw2 * w[j])
                sw += e
                sw2 += e * e
            if sw * sw >= nbasis * sw2 or hw >= cap:
                break
            hw = min(1.2 * hw, cap)
        wpar = 1.0 / hw
    a2 = wpar * wpar
    dnn = 1.0
    if weight_kind == 1:
        dnn = np.inf
        for j in range(n):
            if w[j] > 1e-24:
                dnn = min(dnn, w[j])
        dnn = math.sqrt(dnn) if dnn < np.inf else 1.0
    fsum = 0.0  # fit weights: sum w and sum w d^2 (for the rescaling rho below)
    fd2 = 0.0
    for j in range(n):
        d2 = w[j]
        if weight_kind != 1:
            wj = math.exp(-a2 * d2)
        else:
            wj = (math.sqrt(d2) + dnn) ** (-wpar)
        w[j] = wj
        fsum += wj
        fd2 += wj * d2
        if weight_kind == 2:
            wj = math.exp(-ag2 * d2)
        ex = dd[j, 0]
        ey = dd[j, 1]
        ez = dd[j, 2]
        wsum += wj
        m1[0] += wj * ex
        m1[1] += wj * ey
        m1[2] += wj * ez
        m2[0, 0] += wj * ex * ex
        m2[0, 1] += wj * ex * ey
        m2[0, 2] += wj * ex * ez
        m2[1, 1] += wj * ey * ey
        m2[1, 2] += wj * ey * ez
        m2[2, 2] += wj * ez * ez
    cov = np.empty((3, 3))
    for a in range(3):
        for b in range(a, 3):
            cov[a, b] = m2[a, b] - m1[a] * m1[b] / wsum
            cov[b, a] = cov[a, b]
    _, vecs = np.linalg.eigh(cov)  # ascending eigenvalues: vecs[:, 0] is the normal
    # rescale by the weighted RMS distance so that the basis columns are O(1) where the weights
    # are: the degree-4 normal matrix is then better conditioned by 1 to 2 orders of magnitude
    rho = math.sqrt(fd2 / fsum)
    if not rho > 0.0:
        return False
    inv_rho = 1.0 / rho
    s = np.empty(n)
    t = np.empty(n)
    wz = np.empty(n)  # weight x height over the PCA plane
    for j in range(n):
        s[j] = (dd[j, 0] * vecs[0, 2] + dd[j, 1] * vecs[1, 2] + dd[j, 2] * vecs[2, 2]) * inv_rho
        t[j] = (dd[j, 0] * vecs[0, 1] + dd[j, 1] * vecs[1, 1] + dd[j, 2] * vecs[2, 1]) * inv_rho
        zj = (dd[j, 0] * vecs[0, 0] + dd[j, 1] * vecs[1, 0] + dd[j, 2] * vecs[2, 0]) * inv_rho
        wz[j] = w[j] * zj
    if not (max_gap >= math.pi / 4 and _all_16_sectors_filled(s, t, 1e-9)) and (
        _max_angular_gap(s, t, 1e-9) > max_gap
    ):
        return False
    raw = np.zeros((d2max + 1, d2max + 1))  # raw[a, b] = sum w s^a t^b, a + b <= 2 deg
    rawz = np.zeros((deg + 1, deg + 1))  # rawz[a, b] = sum w z s^a t^b, a + b <= deg
    if deg == 2:
        _raw_moments_deg2(s, t, w, wz, raw, rawz)
        ws = tp = np.empty((0, 0))
    else:
        ws, tp = _raw_moments_high(s, t, w, wz, raw, rawz, deg)
    mom = np.empty((nbasis, nbasis))
    for c in range(nbasis):
        for e in range(nbasis):
            mom[c, e] = raw[exps[c, 0] + exps[e, 0], exps[c, 1] + exps[e, 1]] * inv_fact[c] * inv_fact[e]
    # Height fit z(s, t) over the PCA plane with the same normal matrix. The PCA plane is
    # parallel to the tangent plane at the neighbourhood's centroid, not at p0: at p0 the
    # surface has slope g = (z_s, z_t). In that parametrisation the Laplace-Beltrami operator
    # is, to first order in g, u_ss + u_tt - (z_ss + z_tt) (g . grad u): fold that term into
    # the selector, so that curved surfaces keep second-order accuracy off-centre.
    rhs = np.empty(nbasis)
    for c in range(nbasis):
        rhs[c] = rawz[exps[c, 0], exps[c, 1]] * inv_fact[c]
    lmat, ok = _cholesky_factor(mom, max_condition)
    if not ok:
        return False
    cz = _cholesky_apply(lmat, rhs)
    kappa = cz[i_ss] + cz[i_tt]
    sel = lap_sel.copy()
    sel[i_s] -= kappa * cz[i_s]
    sel[i_t] -= kappa * cz[i_t]
    z = _cholesky_apply(lmat, sel)
    # weight_j = w_j * P(s_j, t_j) / h^2 with P = sum_c z_c s^p t^q / (p! q!)
    inv_h2 = (inv_h * inv_rho) ** 2
    coef = np.zeros((deg + 1, deg + 1))
    for c in range(nbasis):
        coef[exps[c, 0], exps[c, 1]] = z[c] * inv_fact[c] * inv_h2
    if deg > 2:  # from the power tables: one vectorised pass per basis term
        out = data[a0 : a0 + n]
        out[:] = 0.0
        for c in range(nbasis):
            _axpy_prod(out, z[c] * inv_fact[c] * inv_h2, ws[exps[c, 0]], tp[exps[c, 1]])
    for j in range(n if deg == 2 else 0):
        sj = s[j]
        tj = t[j]
        acc = 0.0
        spow = 1.0
        for a in range(deg + 1):
            inner = 0.0
            for b in range(deg - a, -1, -1):  # Horner in t
                inner = inner * tj + coef[a, b]
            acc += spow * inner
            spow *= sj
        data[a0 + j] = w[j] * acc
    # the exact fit annihilates constants; make the stored row do so to rounding, so that
    # absolute temperatures (tens of degrees) do not leak through one-sided stencils
    row_sum = 0.0
    for j in range(n):
        row_sum += data[a0 + j]
    data[a0 + j_self] -= row_sum
    return True


@nb.njit(parallel=True, cache=True)
def _gfdm_parallel(
    points: np.ndarray,
    rows: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    scale: np.ndarray,
    exps: np.ndarray,
    inv_fact: np.ndarray,
    lap_sel: np.ndarray,
    weight_kind: int,
    weight_param: float,
    nn_dist: np.ndarray,
    adaptive_factor: float,
    min_neighbours: int,
    max_gap: float,
    max_condition: float,
) -> tuple:
    m = rows.shape[0]
    data = np.zeros(indices.shape[0])
    valid = np.zeros(m, dtype=np.bool_)
    for r in nb.prange(m):
        valid[r] = _gfdm_row(
            r,
            points,
            rows,
            indptr,
            indices,
            scale,
            exps,
            inv_fact,
            lap_sel,
            weight_kind,
            weight_param,
            nn_dist,
            adaptive_factor,
            min_neighbours,
            max_gap,
            max_condition,
            data,
        )
    return data, valid


@nb.njit(cache=True)
def _gfdm_serial(
    points: np.ndarray,
    rows: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    scale: np.ndarray,
    exps: np.ndarray,
    inv_fact: np.ndarray,
    lap_sel: np.ndarray,
    weight_kind: int,
    weight_param: float,
    nn_dist: np.ndarray,
    adaptive_factor: float,
    min_neighbours: int,
    max_gap: float,
    max_condition: float,
) -> tuple:
    m = rows.shape[0]
    data = np.zeros(indices.shape[0])
    valid = np.zeros(m, dtype=np.bool_)
    for r in range(m):
        valid[r] = _gfdm_row(
            r,
            points,
            rows,
            indptr,
            indices,
            scale,
            exps,
            inv_fact,
            lap_sel,
            weight_kind,
            weight_param,
            nn_dist,
            adaptive_factor,
            min_neighbours,
            max_gap,
            max_condition,
            data,
        )
    return data, valid


def gfdm_weights(
    points: np.ndarray,
    rows: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    scale: np.ndarray,
    exps: np.ndarray,
    inv_fact: np.ndarray,
    lap_sel: np.ndarray,
    weight_kind: int,
    weight_param: float,
    nn_dist: np.ndarray,
    adaptive_factor: float,
    min_neighbours: int,
    max_gap: float,
    max_condition: float,
) -> tuple:
    """Stencil weights (K/m^2 per K) for every CSR entry, and the per-row validity.

    Weights: ``weight_kind`` 0 is exp(-(a d/h)^2) with a = ``weight_param``; 1 is
    ((d + d_nn)/h)^-p with p = ``weight_param`` and d_nn the distance to the nearest other point
    (softening, so that p0 itself keeps a finite weight and the constant stays free); 2 is
    exp(-(d/h_w)^2) with h_w = min(c dbar, h / a), c = ``adaptive_factor``, a = ``weight_param``
    and dbar the mean of ``nn_dist`` (N,) m, each point's nearest-neighbour distance, over the
    neighbourhood. ``nn_dist`` is read only by kind 2 (pass an empty array otherwise).

    The normal matrix of the basis s^p t^q / (p! q!) is assembled from the raw weighted moments
    sum_j w_j s_j^a t_j^b (a + b <= 2 degree): 15 products per neighbour at degree 2 and 45 at
    degree 4 instead of the 21 and 120 entries of the matrix.
    """
    if indices.shape[0] < SERIAL_MAX_PAIRS or nb.get_num_threads() == 1:
        return _gfdm_serial(
            points,
            rows,
            indptr,
            indices,
            scale,
            exps,
            inv_fact,
            lap_sel,
            weight_kind,
            weight_param,
            nn_dist,
            adaptive_factor,
            min_neighbours,
            max_gap,
            max_condition,
        )
    return _gfdm_parallel(
        points,
        rows,
        indptr,
        indices,
        scale,
        exps,
        inv_fact,
        lap_sel,
        weight_kind,
        weight_param,
        nn_dist,
        adaptive_factor,
        min_neighbours,
        max_gap,
        max_condition,
    )


# ---------------------------------------------------------------------------------------------
# The paper's per-axis elimination (Eq. 7-10), as a stencil. See laplacian.py for the reading.
# ---------------------------------------------------------------------------------------------


@nb.njit(parallel=True, cache=True)
def paper_weights(
    points: np.ndarray,
    rows: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    scale: np.ndarray,
    min_neighbours: int,
    rel_tol: float,
) -> tuple:
    """Per-entry weights on u_j, per-row weight on u_0, validity and the axes used (bit mask)."""
    m = rows.shape[0]
    data = np.zeros(indices.shape[0])
    self_w = np.zeros(m)
    valid = np.zeros(m, dtype=np.bool_)
    axes_used = np.zeros(m, dtype=np.int8)
    for r in nb.prange(m):
        a0 = indptr[r]
        n = indptr[r + 1] - a0
        if n < min_neighbours:
            continue
        p0 = points[rows[r]]
        h = scale[r]
        tiny = 1e-9 * h
        for a in range(3):
            s2 = 0.0
            s3 = 0.0
            s4 = 0.0
            for j in range(n):
                e = points[indices[a0 + j], a] - p0[a]
                e2 = e * e
                s2 += e2
                s3 += e2 * e
                s4 += e2 * e2
            # dz = 0 on an axis-aligned flat board: the axis carries no information; drop its term
            if s2 <= n * (rel_tol * h) ** 2:
                continue
            det = s2 * s4 - s3 * s3
            if det <= rel_tol * s2 * s4:
                continue
            # minimum-norm A = alpha*dk + gamma*dk^2 with C1 = A.dk = 0 and A.dk^2 = 2 (C2 = 1)
            alpha = -2.0 * s3 / det
            gamma = 2.0 * s2 / det
            acc = 0.0
            for j in range(n):
                q = points[indices[a0 + j]]
                e = q[a] - p0[a]
                d = math.sqrt((q[0] - p0[0]) ** 2 + (q[1] - p0[1]) ** 2 + (q[2] - p0[2]) ** 2)
                if d <= tiny:
                    continue
                wj = (alpha * e + gamma * e * e) * abs(e) / d  # A_j * |dk_j| / |P0Pj|  (Eq. 7)
                data[a0 + j] += wj
                acc += wj
            self_w[r] -= acc
            axes_used[r] |= 1 << a
        valid[r] = axes_used[r] != 0
    return data, self_w, valid, axes_used
