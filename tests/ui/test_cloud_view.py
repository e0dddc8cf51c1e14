"""The Teach step's live 3D view (gui3d: a pyvistaqt QtInteractor needs OpenGL, run under Xvfb)."""

import numpy as np
import pytest

from thermoteach_app.core.frames import Label
from thermoteach_app.core.live_cloud import CloudSnapshot
from thermoteach_app.core.thermal_display import ThermalDisplay, ThermalRange

pytestmark = pytest.mark.gui3d


def snapshot(n_obj=300, n_hand=50, n_bg=100, index=0):
    rng = np.random.default_rng(index)
    n = n_obj + n_hand + n_bg
    labels = np.r_[
        np.full(n_obj, int(Label.OBJECT)), np.full(n_hand, int(Label.HAND)), np.full(n_bg, int(Label.BACKGROUND))
    ].astype(np.int8)
    xyz = np.c_[rng.uniform(-0.1, 0.1, (n, 2)), rng.uniform(0.9, 1.0, n)].astype(np.float32)
    temp = np.linspace(22.0, 26.0, n).astype(np.float32)
    temp[5] = np.nan
    lap = np.full(n, np.nan, dtype=np.float32)
    lap[:n_obj] = np.linspace(-1000.0, 1000.0, n_obj)  # on the object: -1000 .. 1000 K/m^2
    return CloudSnapshot(
        frame_index=index,
        time_s=index / 10.0,
        xyz_sensor_m=xyz,
        rgb=rng.integers(0, 255, (n, 3), dtype=np.uint8),
        temperature_c=temp,
        labels=labels,
        laplacian_k_per_m2=lap,
        n_fused=4 * n,
    )


@pytest.fixture
def view(qtbot):
    from thermoteach_app.ui.cloud_view import LiveCloudView

    display = ThermalDisplay(ThermalRange(mode="fixed", fixed_c=(22.0, 26.0)))
    v = LiveCloudView(display)
    qtbot.addWidget(v)
    v.resize(600, 400)
    v.show()
    qtbot.waitExposed(v)
    yield v
    v.close_view()


def test_frames_replace_the_arrays_of_the_same_actor(view):
    from thermoteach_app.ui.cloud_view import HAND_RGB

    actor, mesh = view.cloud_actor, view.cloud
    for i in range(3):
        snap = snapshot(n_obj=300 + 50 * i, index=i)
        view.show_snapshot(snap)
        assert view.cloud_actor is actor and view.cloud is mesh  # nothing rebuilt per frame
        assert mesh.n_points == len(snap) and actor.visibility
        np.testing.assert_allclose(mesh.points, snap.xyz_sensor_m, atol=1e-6)
        colours = mesh.point_data["colour"]
        hand = snap.labels == int(Label.HAND)
        assert np.all(colours[hand] == HAND_RGB)
        # RGB mode: the object as the camera saw it, the background dimmed
        obj = snap.labels == int(Label.OBJECT)
        np.testing.assert_array_equal(colours[obj], snap.rgb[obj])
        bg = snap.labels == int(Label.BACKGROUND)
        assert np.all(colours[bg].astype(int) <= snap.rgb[bg].astype(int))
    assert f"frame 2  {len(snap):,} of {snap.n_fused:,} points" in view.info_label.text()
    # without the table, only the hand and the object are drawn
    view.background_box.setChecked(False)
    assert mesh.n_points == int(np.sum(snap.labels != int(Label.BACKGROUND)))
    view.show_snapshot(None)
    assert not actor.visibility


def test_temperature_follows_the_thermal_display_range(view):
    from thermoteach_app.ui.cloud_view import NO_VALUE_RGB
    from thermoteach_app.ui.colormaps import load_lut

    snap = snapshot()
    view.set_mode("temperature")
    view.show_snapshot(snap)
    inferno = load_lut("inferno")
    colours = view.cloud.point_data["colour"]
    t, obj = snap.temperature_c, snap.labels == int(Label.OBJECT)
    # the fixed range 22..26 C: its ends take the map's first and last colours
    assert view.value_range == (22.0, 26.0)
    np.testing.assert_array_equal(colours[0], inferno[0])
    assert np.all(colours[5] == NO_VALUE_RGB)  # no thermal value
    hot = obj & (t > 26.0 - 1e-3)
    assert not hot.any()  # the object spans 22 .. 24.7 C here; at 26 C it would be inferno[-1]
    # a new range redraws without a new frame
    view.display.set(ThermalRange(mode="fixed", fixed_c=(20.0, 24.0)))
    colours = view.cloud.point_data["colour"]
    assert view.value_range == (20.0, 24.0)
    last = int(np.flatnonzero(obj & (t >= 24.0))[0])
    np.testing.assert_array_equal(colours[last], inferno[-1])
    assert "20.0 to 24.0" in view.legend_label.text()


def test_laplacian_is_a_diverging_map_symmetric_about_zero(view):
    snap = snapshot()
    modes = []
    view.on_mode_changed = modes.append
    view.set_mode("laplacian")
    assert modes == ["laplacian"]
    view.show_snapshot(snap)
    lo, hi = view.value_range
    obj_lap = snap.laplacian_k_per_m2[snap.labels == int(Label.OBJECT)]
    assert hi == pytest.approx(np.percentile(np.abs(obj_lap), 99.5), rel=1e-6) and lo == -hi
    colours = view.cloud.point_data["colour"].astype(int)
    lap = np.where(snap.labels == int(Label.OBJECT), snap.laplacian_k_per_m2, np.nan)
    low, high = int(np.nanargmin(lap)), int(np.nanargmax(lap))
    assert lap[low] < 0 < lap[high]
    assert colours[low, 2] > colours[low, 0] + 80  # most negative (the trace): blue
    assert colours[high, 0] > colours[high, 2] + 80  # most positive: red
    bg = snap.labels == int(Label.BACKGROUND)
    np.testing.assert_array_equal(colours[bg], (snap.rgb[bg] * 0.45).astype(np.uint8))  # its RGB, dimmed
    with pytest.raises(ValueError, match="colour mode"):
        view.set_mode("depth")


def test_contact_points_are_drawn_and_cleared(view):
    pts = np.array([[0.0, 0.0, 0.95], [0.01, 0.0, 0.95]])
    view.show_contact_points(pts)
    assert view.contacts.n_points == 2 and view.contact_actor.visibility
    np.testing.assert_allclose(view.contacts.points, pts)
    view.show_contact_points(None)
    assert not view.contact_actor.visibility


def test_the_window_feeds_the_view_from_a_worker_and_during_a_take(qtbot, make_window, tmp_path):
    from tests.support.sim import small_cell_spec
    from thermoteach_app.core.session import LiveSession
    from thermoteach_app.ui.cloud_view import LiveCloudView

    window = make_window(LiveSession(None), sessions_root=tmp_path, cloud_view_factory=LiveCloudView)
    view = window.cloud_view
    assert isinstance(view, LiveCloudView) and window.views.cloud_view is view
    spec = small_cell_spec()
    with qtbot.waitSignal(window.source_opened, timeout=30000):
        window.open_source(lambda: spec, spec.description)
    qtbot.waitUntil(lambda: view.snapshot is not None and view.snapshot.frame_index >= 1, timeout=30000)
    snap = view.snapshot
    assert (snap.labels == int(Label.OBJECT)).sum() > 100 and view.cloud.n_points == len(snap)
    # the Laplacian is computed only once the view asks for it
    assert snap.laplacian_k_per_m2 is None
    view.set_mode("laplacian")
    qtbot.waitUntil(lambda: view.snapshot.laplacian_k_per_m2 is not None, timeout=30000)
    # another step shown: the frames are no longer fused for the view; back on Teach they are
    cloud = window.session.live_cloud
    window.tabs.setCurrentWidget(window.edit_page)
    assert window.session.live_cloud is None
    window.tabs.setCurrentWidget(window.teach_page)
    assert window.session.live_cloud is cloud
    window.close()
    assert view._closed and window.session.live_cloud is None


def test_a_stroke_drawn_in_the_3d_view_becomes_the_drawn_stroke(qtbot, make_window, tmp_path):
    from PySide6.QtCore import QPoint, Qt

    from tests.support.sim import small_cell_spec
    from thermoteach_app.core.session import LiveSession
    from thermoteach_app.ui import picking
    from thermoteach_app.ui.cloud_view import LiveCloudView
    from thermoteach_app.ui.sources import DRAWN_STROKE

    window = make_window(LiveSession(None), sessions_root=tmp_path, cloud_view_factory=LiveCloudView)
    window.resize(1500, 1100)  # a 3D pane big enough to draw in
    view = window.cloud_view
    spec = small_cell_spec()
    with qtbot.waitSignal(window.source_opened, timeout=30000):
        window.open_source(lambda: spec, spec.description)
    qtbot.waitUntil(lambda: view.snapshot is not None, timeout=30000)
    window.play_action.setChecked(False)  # a still frame to draw on
    qtbot.wait(200)
    view.plotter.camera.zoom(2.0)  # the plate fills the pane
    assert view.draw_button.isVisible()
    # drag along the simulator's own stroke (it lies on the work object), 3D sensor frame
    truth = spec.sensor.stroke_truth().polyline_sensor
    along = truth[np.linspace(0, len(truth) - 1, 12).astype(int)]
    target = view.plotter.interactor
    xy = picking.project(along, view.world_to_ndc(), target.width(), target.height())
    pts = [QPoint(int(round(x)), int(round(y))) for x, y in xy]
    view.draw_button.setChecked(True)
    qtbot.mousePress(target, Qt.MouseButton.LeftButton, pos=pts[0])
    for q in pts[1:]:
        qtbot.mouseMove(target, q)
    qtbot.mouseRelease(target, Qt.MouseButton.LeftButton, pos=pts[-1])
    assert window.controls.stroke == DRAWN_STROKE, window.last_error
    assert not view.draw_button.isChecked()  # one stroke, then the view turns again
    drawn = window._drawn
    rig = spec.sensor.rig
    in_sensor = rig.T_rgb_sensor.inverse().apply(drawn.points_rgb_m)
    # every point of the drawn stroke lies within 2 mm of the true stroke it was drawn along
    d = np.linalg.norm(in_sensor[:, None] - truth[None], axis=2).min(axis=1)
    assert d.max() < 0.002 and drawn.length_m > 0.8 * np.linalg.norm(np.diff(along, axis=0), axis=1).sum()
    # shown as the amber line in the 3D view
    assert view.drawn_actor.visibility and view.drawn.n_points == len(in_sensor)
