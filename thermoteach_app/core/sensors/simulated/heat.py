"""The residual heat trace a finger leaves on the work object.

Physics
-------
* Depth: while the finger touches a surface element (dwell ``t_c``), skin and object act as two
  half-spaces and the interface sits at the contact temperature ``T_c`` (effusivities). After
  lift-off the surface is insulated but for a weak convective/radiative loss ``h``. The surface
  excess over time is solved numerically (implicit finite differences into the object's wall
  thickness, insulated back), once per material, wall and loss coefficient, for a table of
  dwell times; it is *not* the closed form of the notes, which only approximates it.
* Lateral: every contact sample's heat spreads as a Gaussian whose variance grows as
  ``sigma(tau)^2 = sigma0^2 + 2 alpha tau``. For an insulated surface and a Gaussian initial
  footprint, 3D conduction factorizes exactly into the 1D depth solution times this 2D Gaussian,
  whose amplitude falls as ``sigma0^2 / sigma^2`` (energy conservation).
* A stroke is a dense chain of contact samples (spacing ``ds``); each contributes
  ``A(tau) * w * G2(x - x_k, sigma(tau))`` with ``w = sqrt(2 pi) sigma0 ds`` so that a long
  straight stroke reaches the 1D amplitude on its centre line at ``tau = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from thermoteach_app.core.sensors.simulated.materials import Material

F64 = NDArray[np.float64]

#: Dwell times tabulated by the depth solver, seconds (a finger's 8 to 12 mm contact at 5 to
#: 100 mm/s, plus a standing touch of several seconds).
DWELL_GRID_S = np.geomspace(0.01, 10.0, 19)
#: Ages after lift-off tabulated, seconds (beyond the last one the decay continues as tau^-1/2).
AGE_GRID_S = np.concatenate([[0.0], np.geomspace(1e-3, 3600.0, 240)])


def _response_table_uncached(alpha: float, k: float, thickness_m: float, h: float) -> F64:
    """Normalized surface excess ``dT_s / dT_c`` (len(DWELL_GRID_S), len(AGE_GRID_S)) after each dwell.

    Implicit (backward Euler) finite volumes on a geometrically graded grid into the wall (first
    cell 2 um, growth 8 %), insulated back. Contact phase: the surface node is held at 1 (the
    contact temperature); one run with time steps that land on every tabulated dwell keeps a
    snapshot of the profile at each. Free phase: a Robin condition ``-k dT/dz = -h T`` (loss to
    the room) from each snapshot, all dwells solved together as columns of one system.
    """
    from scipy.linalg import solve_banded

    dz0, growth = 2e-6, 1.08
    widths = [dz0]
    while sum(widths) < thickness_m:
        widths.append(widths[-1] * growth)
    z = np.concatenate([[0.0], np.cumsum(widths)])
    z *= thickness_m / z[-1]
    dz = np.diff(z)
    n = z.size
    vol = np.empty(n)  # control-volume length per node, m
    vol[0], vol[-1] = dz[0] / 2, dz[-1] / 2
    vol[1:-1] = (dz[:-1] + dz[1:]) / 2
    cond = alpha / dz  # conductance between nodes i and i+1 per unit heat capacity, m/s
    rho_c = k / alpha

    def step(temp: F64, dt: float, dirichlet: bool) -> F64:
        ab = np.zeros((3, n))
        diag = vol / dt
        diag[:-1] += cond
        diag[1:] += cond
        ab[1] = diag
        ab[0, 1:] = -cond
        ab[2, :-1] = -cond
        rhs = temp * (vol / dt)[:, None]
        if dirichlet:
            ab[1, 0], ab[0, 1] = 1.0, 0.0
            rhs[0] = 1.0
        else:
            ab[1, 0] += h / rho_c
        return solve_banded((1, 1), ab, rhs, check_finite=False)

    # Contact phase: geometric steps, each tabulated dwell hit exactly.
    snapshots = np.zeros((n, DWELL_GRID_S.size))
    temp = np.zeros((n, 1))
    t = 0.0
    for j, target in enumerate(DWELL_GRID_S):
        while t < target - 1e-12:
            dt = min(max(t * 0.08, target * 1e-5), target - t)
            temp = step(temp, dt, True)
            t += dt
        snapshots[:, j] = temp[:, 0]
    # Free phase: fine first steps (the surface leaves the contact temperature at once).
    ages, values = [0.0], [np.ones(DWELL_GRID_S.size)]
    tau, dt, temp = 0.0, 1e-6, snapshots
    while tau < AGE_GRID_S[-1]:
        temp = step(temp, dt, False)
        tau += dt
        ages.append(tau)
        values.append(temp[0].copy())
        dt = min(dt * 1.06, max(tau, 1e-6) * 0.06) if tau < 1e-3 else tau * 0.06
    a = np.asarray(ages)
    v = np.asarray(values)
    return np.stack([np.interp(AGE_GRID_S, a, v[:, j]) for j in range(DWELL_GRID_S.size)])


@lru_cache(maxsize=32)
def _response_table(alpha: float, k: float, thickness_m: float, h: float) -> F64:
    return _response_table_uncached(alpha, k, thickness_m, h)


@dataclass(frozen=True)
class DepthResponse:
    """Numerical surface response of a wall of one material to a finger contact.

    Parameters
    ----------
    material:
        The object's material.
    thickness_m:
        Wall thickness of the object (m); its back face is insulated.
    loss_w_m2k:
        Combined convective and radiative loss coefficient of the free surface, W/(m^2 K).
    """

    material: Material
    thickness_m: float = 0.01
    loss_w_m2k: float = 5.0

    def table(self) -> F64:
        """(len(DWELL_GRID_S), len(AGE_GRID_S)) normalized surface excess, cached per process."""
        m = self.material
        return _response_table(m.diffusivity_m2_s, m.conductivity_w_mk, self.thickness_m, self.loss_w_m2k)

    def __call__(self, age_s: F64, dwell_s: F64) -> F64:
        """Normalized surface excess ``dT_s / dT_c`` (N,) at ages (N,) s after contacts of dwell (N,) s.

        Bilinear in (log dwell, log age); ages beyond the table continue as ``tau^-1/2`` (the
        far-field law of an instantaneous source on an insulated half-space).
        """
        tab = self.table()
        age = np.maximum(np.asarray(age_s, dtype=np.float64), 0.0)
        dwell = np.clip(np.asarray(dwell_s, dtype=np.float64), DWELL_GRID_S[0], DWELL_GRID_S[-1])
        ld = np.log(DWELL_GRID_S)
        fd = np.interp(np.log(dwell), ld, np.arange(ld.size))
        i0 = np.clip(np.floor(fd).astype(int), 0, ld.size - 2)
        wd = fd - i0
        a_tab = AGE_GRID_S
        la = np.log(np.maximum(a_tab, 1e-12))
        la[0] = np.log(1e-6)
        fa = np.interp(np.log(np.clip(age, 1e-6, a_tab[-1])), la, np.arange(la.size))
        j0 = np.clip(np.floor(fa).astype(int), 0, la.size - 2)
        wa = fa - j0
        v = (1 - wd) * ((1 - wa) * tab[i0, j0] + wa * tab[i0, j0 + 1]) + wd * (
            (1 - wa) * tab[i0 + 1, j0] + wa * tab[i0 + 1, j0 + 1]
        )
        beyond = age > a_tab[-1]
        if np.any(beyond):
            v = np.where(beyond, v * np.sqrt(a_tab[-1] / np.maximum(age, a_tab[-1])), v)
        return v


@dataclass
class ContactSamples:
    """The contact samples of one stroke (world frame).

    Attributes
    ----------
    points:
        (K, 3) sample positions on the object surface, metres.
    t_end_s:
        (K,) time the finger's contact patch leaves each sample, seconds.
    dwell_s:
        (K,) how long each sample was covered, seconds.
    delta_c_k:
        (K,) contact temperature minus object temperature, kelvin.
    sigma0_m:
        (K,) initial lateral standard deviation of the footprint, metres.
    ds_m:
        (K,) stroke length each sample stands for, metres.
    """

    points: F64
    t_end_s: F64
    dwell_s: F64
    delta_c_k: F64
    sigma0_m: F64
    ds_m: F64


class HeatTrace:
    """Excess surface temperature of the object over its initial temperature, at any time.

    Parameters
    ----------
    samples:
        The stroke's contact samples.
    response:
        The material's depth response.
    floor_k:
        Samples whose stroke is cooler than this (kelvin) are skipped (far below NETD).
    """

    def __init__(self, samples: ContactSamples, response: DepthResponse, floor_k: float = 1e-4) -> None:
        self.samples = samples
        self.response = response
        self.alpha = response.material.diffusivity_m2_s
        self.floor_k = floor_k

    def amplitudes(self, time_s: float) -> tuple[F64, F64, NDArray[np.bool_]]:
        """Per-sample peak (K,) kelvin, width sigma (K,) m, and whether it is lifted (age > 0)."""
        s = self.samples
        age = time_s - s.t_end_s
        active = age > 0.0
        a1d = np.zeros_like(age)
        if np.any(active):
            a1d[active] = s.delta_c_k[active] * self.response(age[active], s.dwell_s[active])
        sigma2 = s.sigma0_m**2 + 2.0 * self.alpha * np.maximum(age, 0.0)
        weight = np.sqrt(2.0 * np.pi) * s.sigma0_m * s.ds_m
        peak = a1d * weight / (2.0 * np.pi * sigma2)
        return peak, np.sqrt(sigma2), active

    def evaluate(self, points: F64, time_s: float, tree: object | None = None) -> F64:
        """Excess temperature (N,) kelvin at surface points (N, 3) m (world frame) at ``time_s``.

        Samples still under the finger are left out (their surface is hidden by it). ``tree``
        may be a prebuilt ``scipy.spatial.cKDTree`` over ``points`` (static scene points).
        """
        from scipy.spatial import cKDTree

        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must be (N, 3), got {pts.shape}")
        out = np.zeros(pts.shape[0])
        peak, sigma, active = self.amplitudes(time_s)
        # A sample matters if the stroke it belongs to is warmer than floor_k on its centre line
        # (the line sum of many samples, peak * sqrt(2 pi) sigma / ds); each is cut at 4 sigma.
        line_peak = peak * np.sqrt(2.0 * np.pi) * sigma / np.maximum(self.samples.ds_m, 1e-9)
        keep = np.flatnonzero(active & (line_peak > self.floor_k))
        if keep.size == 0 or pts.shape[0] == 0:
            return out
        radius = 4.0 * sigma[keep]
        kd = tree if tree is not None else cKDTree(pts)
        lists = kd.query_ball_point(self.samples.points[keep], radius)  # type: ignore[attr-defined]
        counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=keep.size)
        if counts.sum() == 0:
            return out
        idx = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])
        which = np.repeat(keep, counts)
        d2 = np.sum((pts[idx] - self.samples.points[which]) ** 2, axis=1)
        vals = peak[which] * np.exp(-0.5 * d2 / sigma[which] ** 2)
        np.add.at(out, idx, vals)
        return out
