"""Heat physics of the simulator against closed forms (effusivity contact, half-space conduction)."""

from __future__ import annotations

import numpy as np
import pytest
from sim_support import FAST

from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
from thermoteach_app.core.sensors.simulated.config import SimulationConfig
from thermoteach_app.core.sensors.simulated.heat import DepthResponse
from thermoteach_app.core.sensors.simulated.materials import MATERIALS, contact_temperature_c


def test_contact_temperature_from_effusivities():
    # Notes: skin 33 C (e = 1180) on ABS 22 C (e = 540) gives about 29.5 C; on aluminium +0.5 K.
    t_abs = contact_temperature_c(33.0, 22.0, MATERIALS["abs"].effusivity)
    assert t_abs == pytest.approx((1180 * 33 + 540 * 22) / (1180 + 540), abs=1e-9)
    assert t_abs == pytest.approx(29.5, abs=0.1)
    t_al = contact_temperature_c(33.0, 22.0, MATERIALS["aluminium"].effusivity)
    assert t_al - 22.0 == pytest.approx(0.5, abs=0.05)


def test_cell_uses_the_contact_temperature():
    cell = SimulatedCell(SimulationConfig(material="pla", skin_c=34.0, object_c=20.0, ambient_c=20.0, **FAST))
    expected = (1180 * 34.0 + 420 * 20.0) / (1180 + 420)
    assert cell.contact_c == pytest.approx(expected, abs=1e-9)
    assert cell.stroke_truth().extra["contact_temperature_c"] == pytest.approx(expected)


@pytest.mark.parametrize("dwell", [0.05, 0.5, 2.0])
def test_depth_solver_matches_half_space_solution(dwell):
    # A thick insulated wall after a Dirichlet contact of length t_c: the surface follows the
    # exact half-space solution (2/pi) arcsin(sqrt(t_c / (tau + t_c))) (Carslaw & Jaeger).
    resp = DepthResponse(MATERIALS["abs"], thickness_m=0.02, loss_w_m2k=0.0)
    tau = np.array([0.01, 0.1, 1.0, 5.0, 30.0, 120.0])
    exact = (2 / np.pi) * np.arcsin(np.sqrt(dwell / (tau + dwell)))
    np.testing.assert_allclose(resp(tau, np.full(tau.size, dwell)), exact, rtol=0.03)


def test_thin_aluminium_wall_saturates():
    # Aluminium conducts across a 50 mm wall within a minute: an insulated wall keeps the heat
    # a contact put in (2 e sqrt(t_c / pi) per kelvin of contact excess, half-space dwell), so
    # the surface settles at that energy over rho c L.
    al = MATERIALS["aluminium"]
    wall = 0.05
    resp = DepthResponse(al, thickness_m=wall, loss_w_m2k=0.0)
    dwell = 0.4
    plateau = 2 * al.effusivity * np.sqrt(dwell / np.pi) / (al.heat_capacity_j_m3k * wall)
    got = resp(np.array([1000.0]), np.array([dwell]))[0]
    assert got == pytest.approx(plateau, rel=0.03)


def test_decay_curve_against_closed_form():
    # The notes: dT(tau) ~ (2/pi) dT_c sqrt(t_c / (tau + t_c)), ABS, t_c = 0.5 s. The simulator
    # solves conduction numerically and spreads the trace laterally: within 20 % of the form.
    a = 0.005
    speed = 2 * a / 0.5  # the contact patch covers each point for t_c = 2 a / v = 0.5 s
    cfg = SimulationConfig(speed_m_s=speed, contact_radius_m=a, pressure_variation=0.0, **FAST)
    cell = SimulatedCell(cfg)
    truth = cell.stroke_truth()
    mid = truth.polyline_sensor.shape[0] // 2
    point = truth.polyline_sensor[mid : mid + 1]
    t_off = truth.times_s[mid] + a / speed
    delta_c = (1180 * 33 + 540 * 22) / (1180 + 540) - 22.0
    taus = np.array([0.5, 2.0, 10.0, 30.0])
    sim = np.array([cell.surface_excess_k(point, t_off + tau)[0] for tau in taus])
    closed = (2 / np.pi) * delta_c * np.sqrt(0.5 / (taus + 0.5))
    np.testing.assert_allclose(sim, closed, rtol=0.20)
    assert np.all(np.diff(sim) < 0)
    # Under the finger (before the patch leaves) the point is not part of the visible trace.
    assert cell.surface_excess_k(point, truth.times_s[mid])[0] < 0.5 * sim[0]


def test_lateral_width_grows_with_diffusivity():
    # sigma(tau)^2 = sigma0^2 + 2 alpha tau: the across-stroke profile of a straight stroke is a
    # Gaussian whose variance we measure at two ages.
    cfg = SimulationConfig(pressure_variation=0.0, material="abs", **FAST)
    cell = SimulatedCell(cfg)
    truth = cell.stroke_truth()
    mid = truth.polyline_sensor.shape[0] // 2
    p_world = cell.plan.points[mid]
    offsets = np.linspace(-0.04, 0.04, 161)
    line = np.tile(p_world, (offsets.size, 1))
    line[:, 1] += offsets  # the stroke runs along x: y is across
    pts_sensor = cell.T_sensor_world.apply(line)
    t_off = truth.times_s[mid] + cfg.contact_radius_m / cfg.speed_m_s
    for tau in (1.0, 60.0):
        prof = cell.surface_excess_k(pts_sensor, t_off + tau)
        var = np.sum(prof * offsets**2) / np.sum(prof)
        expected = cfg.trace_sigma0_m**2 + 2 * MATERIALS["abs"].diffusivity_m2_s * tau
        assert var == pytest.approx(expected, rel=0.05)


def test_uneven_pressure_makes_older_spots_hotter():
    # The paper's observation: with uneven pressure, temperature alone does not order the trace.
    cfg = SimulationConfig(pressure_variation=0.6, seed=1, **FAST)
    cell = SimulatedCell(cfg)
    truth = cell.stroke_truth()
    t = truth.extra["t_lift_s"] + 0.3
    temps = cell.surface_excess_k(truth.polyline_sensor, t)
    inner = slice(40, -40)  # away from the ends
    temp, pres = temps[inner], truth.extra["pressure"][inner]
    diff = temp[:, None] - temp[None, :]  # diff[i, j] > 0: point i hotter than point j
    older = np.triu(np.ones_like(diff, dtype=bool), k=1)  # i earlier (older) than j
    assert np.any(diff[older] > 0.2)
    # Temperature follows pressure once the steady age trend is removed.
    age = t - truth.times_s[inner]
    detrended = temp / np.sqrt(1.0 / (age + 0.3))
    assert np.corrcoef(detrended, pres)[0, 1] > 0.5


def test_mean_pressure_scales_the_profile_the_contact_patch_and_the_trace():
    # the same stroke and seed at nominal, light and firm pressure: the profile scales by the
    # mean, the contact radius as its cube root (Hertz), and a firmer touch leaves a warmer trace
    cells = {p: SimulatedCell(SimulationConfig(pressure=p, seed=3, **FAST)) for p in (0.5, 1.0, 1.5)}
    truth = {p: c.stroke_truth() for p, c in cells.items()}
    p1, r1 = truth[1.0].extra["pressure"], truth[1.0].extra["contact_radius_m"]
    for p in (0.5, 1.5):
        np.testing.assert_allclose(truth[p].extra["pressure"], p * p1, rtol=1e-12)
        np.testing.assert_allclose(truth[p].extra["contact_radius_m"], r1 * np.cbrt(p), rtol=1e-12)
    t = truth[1.0].extra["t_lift_s"] + 0.3
    inner = slice(40, -40)
    excess = {p: float(np.median(c.surface_excess_k(truth[1.0].polyline_sensor, t)[inner])) for p, c in cells.items()}
    assert excess[0.5] < excess[1.0] < excess[1.5]
    with pytest.raises(ValueError, match="pressure"):
        SimulationConfig(pressure=2.5)
