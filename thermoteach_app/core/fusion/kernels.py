"""Compiled (numba) loops of the fusion: back-projection, projection, z-buffer splat, sampling.

Each kernel is one pass over the points with no temporary arrays: a 300k-point region fuses in
about 40 ms on one core (see ``docs/fusion.md``). The kernels are private: call them through
:mod:`thermoteach_app.core.fusion.ops` or the :class:`~thermoteach_app.core.fusion.Fuser`, which
check shapes and units. Loops are written out without helper functions where it mattered:
inlined helpers made the splat four times and the back-projection twice as slow.
They are compiled on first use and cached on disk (``cache=True``), so only the very first call
on a machine pays the compile time.

Pixel convention (OpenCV): pixel (r, c) covers ``c - 0.5 <= u < c + 0.5``, ``r - 0.5 <= v < r + 0.5``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, nogil=True)
def backproject(depth, rays, row0, row1, col0, col1, inner, mask, use_mask):  # pragma: no cover - compiled
    """Points of the valid depth pixels of a box, the region's points first.

    ``depth`` (H, W) float32 m; ``rays`` (H*W, 3) float32 unit-depth rays; the box is
    ``[row0, row1) x [col0, col1)``; ``inner`` = (r0, r1, c0, c1) is the region's box inside
    it, ``mask`` (H, W) bool restricts the region further when ``use_mask``.

    Returns xyz (M, 3) float64, the flat pixel index (M,) int64, the relative depth slope (M,)
    float32 and n_in: points [0, n_in) are the region's, in row-major order, the rest are
    occluder candidates. The relative depth slope is the depth change per depth pixel divided
    by the depth (1/px): per image axis the smaller of the two one-sided differences (so a
    depth edge on one side does not count), combined as sqrt(s_row^2 + s_col^2).
    """
    h, w = depth.shape
    nr = row1 - row0
    off_in = np.empty(nr, np.int64)
    off_out = np.empty(nr, np.int64)
    cnt_out = np.empty(nr, np.int64)
    n_in = 0
    for rr in range(nr):
        r = row0 + rr
        in_rows = r >= inner[0] and r < inner[1]
        ci = 0
        co = 0
        for c in range(col0, col1):
            d = depth[r, c]
            if d > 0.0 and d < np.inf:
                if in_rows and c >= inner[2] and c < inner[3] and (not use_mask or mask[r, c]):
                    ci += 1
                else:
                    co += 1
        off_in[rr] = n_in
        n_in += ci
        cnt_out[rr] = co
    n_all = n_in
    for rr in range(nr):
        off_out[rr] = n_all
        n_all += cnt_out[rr]
    xyz = np.empty((n_all, 3), np.float64)
    pix = np.empty(n_all, np.int64)
    slope = np.empty(n_all, np.float32)
    for rr in range(row1 - row0):
        r = row0 + rr
        in_rows = r >= inner[0] and r < inner[1]
        k_in = off_in[rr]
        k_out = off_out[rr]
        for c in range(col0, col1):
            d = depth[r, c]
            if d > 0.0 and d < np.inf:
                if in_rows and c >= inner[2] and c < inner[3] and (not use_mask or mask[r, c]):
                    k = k_in
                    k_in += 1
                else:
                    k = k_out
                    k_out += 1
                i = r * w + c
                dd = np.float64(d)
                px = rays[i, 0] * dd
                py = rays[i, 1] * dd
                pz = rays[i, 2] * dd
                xyz[k, 0] = px
                xyz[k, 1] = py
                xyz[k, 2] = pz
                pix[k] = i
                s_col = np.inf
                if c > 0:
                    a = depth[r, c - 1]
                    if a > 0.0 and a < np.inf:
                        s_col = abs(a - d)
                if c + 1 < w:
                    a = depth[r, c + 1]
                    if a > 0.0 and a < np.inf:
                        s_col = min(s_col, abs(a - d))
                s_row = np.inf
                if r > 0:
                    a = depth[r - 1, c]
                    if a > 0.0 and a < np.inf:
                        s_row = abs(a - d)
                if r + 1 < h:
                    a = depth[r + 1, c]
                    if a > 0.0 and a < np.inf:
                        s_row = min(s_row, abs(a - d))
                if s_col == np.inf:
                    s_col = 0.0
                if s_row == np.inf:
                    s_row = 0.0
                slope[k] = np.sqrt(s_col * s_col + s_row * s_row) / d
    return xyz, pix, slope, n_in


@njit(cache=True, nogil=True, parallel=True)
def project(xyz, cp, uv, z):  # pragma: no cover - compiled
    """Project (N, 3) points into a camera with OpenCV's distortion model.

    ``cp`` (``ops.camera_params``): rotation (9, row-major) and translation (3) of T_cam_src,
    fx, fy, cx, cy, the 8 distortion coefficients (k1, k2, p1, p2, k3, k4, k5, k6), a flag
    "distorted" and a flag "rational". Writes pixel coordinates into ``uv`` (N, 2) (NaN where
    the camera depth is not positive) and the camera depth into ``z`` (N,), float32 or float64.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
        cp[0],
        cp[1],
        cp[2],
        cp[3],
        cp[4],
        cp[5],
        cp[6],
        cp[7],
        cp[8],
    )
    t0, t1, t2, fx, fy, cx, cy = cp[9], cp[10], cp[11], cp[12], cp[13], cp[14], cp[15]
    k1, k2, p1, p2, k3, k4, k5, k6 = cp[16], cp[17], cp[18], cp[19], cp[20], cp[21], cp[22], cp[23]
    distorted = cp[24] != 0.0
    rational = cp[25] != 0.0
    for i in prange(xyz.shape[0]):
        px, py, pz = xyz[i, 0], xyz[i, 1], xyz[i, 2]
        x = r00 * px + r01 * py + r02 * pz + t0
        y = r10 * px + r11 * py + r12 * pz + t1
        zc = r20 * px + r21 * py + r22 * pz + t2
        z[i] = zc
        if not zc > 0.0:
            uv[i, 0] = np.nan
            uv[i, 1] = np.nan
            continue
        iz = 1.0 / zc
        xn = x * iz
        yn = y * iz
        if distorted:
            r2 = xn * xn + yn * yn
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            if rational:
                radial /= 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
            xd = xn * radial + 2.0 * p1 * xn * yn + p2 * (r2 + 2.0 * xn * xn)
            yd = yn * radial + p1 * (r2 + 2.0 * yn * yn) + 2.0 * p2 * xn * yn
            xn, yn = xd, yd
        uv[i, 0] = fx * xn + cx
        uv[i, 1] = fy * yn + cy


@njit(cache=True, nogil=True)
def splat_min(uv, z, zbuf):  # pragma: no cover - compiled
    """Lower ``zbuf`` (h, w) float32 (+inf where nothing was splatted) to the smallest depth per pixel.

    Returns the bounding box (r0, r1, c0, c1), half-open, of the pixels written (empty: r0 >= r1).
    Written out, without helpers: an inlined helper made this loop four times slower.
    """
    h, w = zbuf.shape
    r0, r1, c0, c1 = h, 0, w, 0
    for i in range(z.shape[0]):
        u = uv[i, 0]
        v = uv[i, 1]
        # NaN fails both comparisons, so points behind the camera are skipped here.
        if not (u >= -0.5 and u < w - 0.5 and v >= -0.5 and v < h - 0.5):
            continue
        c = int(u + 0.5)
        r = int(v + 0.5)
        zi = np.float32(z[i])
        if zi < zbuf[r, c]:
            zbuf[r, c] = zi
        r0 = min(r0, r)
        r1 = max(r1, r + 1)
        c0 = min(c0, c)
        c1 = max(c1, c + 1)
    return r0, r1, c0, c1


@njit(cache=True, nogil=True)
def min_filter_into(zbuf, radius, r0, r1, c0, c1, out):  # pragma: no cover - compiled
    """(2 radius + 1)^2 minimum filter of an (h, w) float32 image whose finite pixels lie in a box.

    Separable; writes ``out`` only inside the box grown by ``radius`` (elsewhere the filtered
    image would be +inf) and returns that box.
    """
    h, w = zbuf.shape
    if r0 >= r1:
        return r0, r1, c0, c1
    ra = max(0, r0 - radius)
    rb = min(h, r1 + radius)
    ca = max(0, c0 - radius)
    cb = min(w, c1 + radius)
    tmp = np.empty((rb - ra, cb - ca), np.float32)
    tmp[:, :] = np.inf
    for r in range(r0, r1):
        for c in range(ca, cb):
            m = zbuf[r, c]
            for cc in range(max(ca, c - radius), min(cb, c + radius + 1)):
                m = min(m, zbuf[r, cc])
            tmp[r - ra, c - ca] = m
    for r in range(ra, rb):
        for c in range(ca, cb):
            m = tmp[r - ra, c - ca]
            for rr in range(max(ra, r - radius), min(rb, r + radius + 1)):
                m = min(m, tmp[rr - ra, c - ca])
            out[r, c] = m
    return ra, rb, ca, cb


@njit(cache=True, nogil=True, inline="always")
def _taps(u, v, zi, h, w, zmin, use_z, tol):  # pragma: no cover - compiled
    """Visibility and bilinear taps of one point; weight 0 for taps that see a nearer surface.

    Returns (ok, r0, r1, c0, c1, w00, w01, w10, w11, wsum); ok is False when the point lies
    outside the image or is hidden. Within half a pixel of the border the edge is repeated.
    The point's own pixel (the one it falls on) is always one of the four taps.
    """
    if not (u >= -0.5 and u < w - 0.5 and v >= -0.5 and v < h - 0.5):
        return False, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0
    uc = min(max(u, 0.0), w - 1.0)
    vc = min(max(v, 0.0), h - 1.0)
    c0 = min(int(uc), w - 1)
    r0 = min(int(vc), h - 1)
    c1 = min(c0 + 1, w - 1)
    r1 = min(r0 + 1, h - 1)
    a = uc - c0
    b = vc - r0
    w00 = (1.0 - a) * (1.0 - b)
    w01 = a * (1.0 - b)
    w10 = (1.0 - a) * b
    w11 = a * b
    if use_z:
        z00 = zmin[r0, c0]
        z01 = zmin[r0, c1]
        z10 = zmin[r1, c0]
        z11 = zmin[r1, c1]
        # The pixel the point falls on: the nearest tap.
        own = (z00 if a < 0.5 else z01) if b < 0.5 else (z10 if a < 0.5 else z11)
        if zi > own + tol:
            return False, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0
        if z00 + tol < zi:
            w00 = 0.0
        if z01 + tol < zi:
            w01 = 0.0
        if z10 + tol < zi:
            w10 = 0.0
        if z11 + tol < zi:
            w11 = 0.0
    wsum = w00 + w01 + w10 + w11
    return wsum > 0.0, r0, r1, c0, c1, w00, w01, w10, w11, wsum


@njit(cache=True, nogil=True, inline="always")
def _tolerance(zi, j, tol_abs, tol_rel, slope, slope_scale, slope_cap):  # pragma: no cover - compiled
    """max(tol_abs, tol_rel z) + min(slope_cap, slope_scale * slope[j] * z)."""
    tol = max(tol_abs, tol_rel * zi)
    if slope_scale > 0.0:
        tol += min(slope_cap, slope_scale * slope[j] * zi)
    return tol


# The three samplers share _taps and _tolerance (see their docstrings). The visibility test: a
# point is valid when it projects inside the image and, if ``use_z``, its depth is at most
# ``zmin`` (the dilated min-depth image) + tolerance at its pixel; tolerance =
# max(tol_abs, tol_rel * z) + the slope term min(slope_cap, slope_scale * slope[j] * z): the
# relative depth slope per depth pixel converted to camera pixels (a depth pixel's width scales
# with the sensor depth, a camera pixel's with z; ``slope_scale`` holds the focal-length ratio
# and the footprint's reach). Bilinear taps whose pixel sees a surface nearer than the point by more than
# the tolerance get zero weight (the others are renormalized), so that the colour or temperature
# of an occluder never bleeds into a visible point next to its silhouette. Taps of zero weight are
# skipped, so a NaN (dead) pixel there does not spoil the value.


@njit(cache=True, nogil=True, parallel=True)
def sample_scalar(  # pragma: no cover - compiled
    uv, z, n, zmin, use_z, tol_abs, tol_rel, slope, slope_scale, slope_cap, image, values, valid
):
    """Visibility and bilinear value of an (h, w) float image at the points [0, n); NaN where invalid."""
    h, w = image.shape
    for j in prange(n):
        zi = z[j]
        tol = _tolerance(zi, j, tol_abs, tol_rel, slope, slope_scale, slope_cap)
        ok, r0, r1, c0, c1, w00, w01, w10, w11, wsum = _taps(uv[j, 0], uv[j, 1], zi, h, w, zmin, use_z, tol)
        val = np.nan
        if ok:
            acc = 0.0
            if w00 > 0.0:
                acc += w00 * image[r0, c0]
            if w01 > 0.0:
                acc += w01 * image[r0, c1]
            if w10 > 0.0:
                acc += w10 * image[r1, c0]
            if w11 > 0.0:
                acc += w11 * image[r1, c1]
            val = acc / wsum
            ok = np.isfinite(val)
        values[j] = val if ok else np.nan
        valid[j] = ok


@njit(cache=True, nogil=True, parallel=True)
def sample_rgb(  # pragma: no cover - compiled
    uv, z, n, zmin, use_z, tol_abs, tol_rel, slope, slope_scale, slope_cap, image, values, valid
):
    """Visibility and bilinear colour of an (h, w, 3) uint8 image at the points [0, n), rounded; 0 where invalid."""
    h, w = image.shape[0], image.shape[1]
    for j in prange(n):
        zi = z[j]
        tol = _tolerance(zi, j, tol_abs, tol_rel, slope, slope_scale, slope_cap)
        ok, r0, r1, c0, c1, w00, w01, w10, w11, wsum = _taps(uv[j, 0], uv[j, 1], zi, h, w, zmin, use_z, tol)
        valid[j] = ok
        if not ok:
            values[j, 0] = 0
            values[j, 1] = 0
            values[j, 2] = 0
            continue
        inv = 1.0 / wsum
        w00 *= inv
        w01 *= inv
        w10 *= inv
        w11 *= inv
        for ch in range(3):
            acc = 0.5  # round to nearest on the uint8 store
            acc += w00 * image[r0, c0, ch] + w01 * image[r0, c1, ch]
            acc += w10 * image[r1, c0, ch] + w11 * image[r1, c1, ch]
            values[j, ch] = np.uint8(min(acc, 255.0))


@njit(cache=True, nogil=True, parallel=True)
def sample_generic(  # pragma: no cover - compiled
    uv, z, n, zmin, use_z, tol_abs, tol_rel, slope, slope_scale, slope_cap, image, values, valid
):
    """Visibility and bilinear values of an (h, w, C) image at the points [0, n) into (n, C) float64."""
    h, w = image.shape[0], image.shape[1]
    nch = image.shape[2]
    for j in prange(n):
        zi = z[j]
        tol = _tolerance(zi, j, tol_abs, tol_rel, slope, slope_scale, slope_cap)
        ok, r0, r1, c0, c1, w00, w01, w10, w11, wsum = _taps(uv[j, 0], uv[j, 1], zi, h, w, zmin, use_z, tol)
        for ch in range(nch):
            acc = 0.0
            if ok:
                if w00 > 0.0:
                    acc += w00 * image[r0, c0, ch]
                if w01 > 0.0:
                    acc += w01 * image[r0, c1, ch]
                if w10 > 0.0:
                    acc += w10 * image[r1, c0, ch]
                if w11 > 0.0:
                    acc += w11 * image[r1, c1, ch]
                ok = np.isfinite(acc)
            values[j, ch] = acc / wsum if ok else np.nan
        if not ok:
            for ch in range(nch):
                values[j, ch] = np.nan
        valid[j] = ok
