"""Drawing a stroke on the RGB pane of the simulated cell: the mouse, the "Drawn" stroke, what Record hands the simulator."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from tests.support.drawing import project_cv2, surface_points
from tests.support.sim import fake_recording_spec, small_cell_spec
from thermoteach_app.core.sensors.simulated.drawn import drawn_stroke_for_config
from thermoteach_app.core.session import LiveSession
from thermoteach_app.errors import ThermoTeachError
from thermoteach_app.ui import main_window as main_window_module
from thermoteach_app.ui.image_widgets import ImageView, rgb_to_qimage
from thermoteach_app.ui.teach_page import DRAW_HINT

LEFT = Qt.MouseButton.LeftButton
NO_MOD = Qt.KeyboardModifier.NoModifier


def drag(qtbot, view: ImageView, widget_points) -> None:
    """Press at the first widget point, move through the others, release at the last."""
    pts = [QPoint(int(round(p.x())), int(round(p.y()))) for p in widget_points]
    qtbot.mousePress(view, LEFT, NO_MOD, pts[0])
    for p in pts[1:]:
        qtbot.mouseMove(view, p)
    qtbot.mouseRelease(view, LEFT, NO_MOD, pts[-1])


def widget_points_of(view: ImageView, uv: np.ndarray):
    """Widget positions of image coordinates (column, row; pixel centres at integers)."""
    rect = view.image_rect()
    image = view.image()
    sx, sy = rect.width() / image.width(), rect.height() / image.height()
    return [type(rect.topLeft())(rect.x() + (u + 0.5) * sx, rect.y() + (v + 0.5) * sy) for u, v in uv]


def test_image_view_draws_a_polyline_and_ignores_clicks(qtbot):
    view = ImageView()
    qtbot.addWidget(view)
    view.resize(400, 320)
    view.set_image(rgb_to_qimage(np.zeros((256, 320, 3), np.uint8)))
    view.show()
    qtbot.waitExposed(view)
    drawn = []
    view.stroke_drawn.connect(drawn.append)
    uv = np.array([[40.0, 50.0], [120.0, 60.0], [200.0, 140.0]])
    drag(qtbot, view, widget_points_of(view, uv))
    assert drawn == []  # drawing is off by default
    view.set_drawing_enabled(True, "draw here")
    assert view.hint == "draw here"
    drag(qtbot, view, widget_points_of(view, uv))
    assert len(drawn) == 1
    got = drawn[0]
    assert got.shape == (3, 2)
    # widget positions are whole pixels: the image coordinates come back within one widget pixel
    px = 320 / view.image_rect().width()
    np.testing.assert_allclose(got, uv, atol=px)
    assert not view.is_drawing
    # a click is not a drawing
    p = widget_points_of(view, uv[:1])[0]
    qtbot.mouseClick(view, LEFT, NO_MOD, QPoint(int(p.x()), int(p.y())))
    assert len(drawn) == 1
    view.set_overlay(got)
    np.testing.assert_array_equal(view.overlay, got)
    view.grab()  # paints the overlay and the hint without error
    view.set_drawing_enabled(False)
    assert view.hint == ""


def open_small_cell(qtbot, window, **changes):
    def factory():
        return small_cell_spec(**changes)

    with qtbot.waitSignal(window.source_opened, timeout=60000) as blocker:
        window.open_source(factory, "small simulated cell")
    assert blocker.args == [True]
    qtbot.waitUntil(lambda: window.views.rgb_view.image_view.image() is not None, timeout=30000)
    window.set_playing(False)  # a still image to draw on


def draw_on_object(qtbot, window, xy_object_m, kind="plate"):
    """Drag over the RGB pane through the pixels where OpenCV projects object points (x, y m); returns the drawn pixels."""
    view = window.views.rgb_view.image_view
    config = window._spec.simulation
    uv = project_cv2(surface_points(kind, np.asarray(xy_object_m)), config)
    drawn = []
    view.stroke_drawn.connect(drawn.append)
    drag(qtbot, view, widget_points_of(view, uv))
    view.stroke_drawn.disconnect(drawn.append)
    assert len(drawn) == 1
    return drawn[0]


def test_drawing_on_the_rgb_pane_makes_the_drawn_stroke_record_performs(
    qtbot, make_window, dialogs, monkeypatch
):
    window = make_window(LiveSession(None), autostart=False)
    window.resize(1600, 700)
    open_small_cell(qtbot, window)
    view = window.views.rgb_view.image_view
    controls = window.controls
    assert view.drawing_enabled and view.hint == DRAW_HINT
    assert controls.stroke_box.findData("polyline") == -1 and not controls.clear_drawing_button.isEnabled()

    # a line across the plate, 8 cm along x at y = 2 cm, drawn through 21 mouse positions
    xy = np.column_stack([np.linspace(-0.04, 0.04, 21), np.full(21, 0.02)])
    pixels = draw_on_object(qtbot, window, xy)
    assert dialogs == []
    assert controls.stroke_box.currentData() == "polyline" and controls.stroke_box.currentText() == "Drawn"
    assert controls.clear_drawing_button.isEnabled()
    polyline = np.asarray(controls.drawn_polyline_object_m)
    # the core's mapping of the very pixels drawn
    image = view.image()
    expected = drawn_stroke_for_config(pixels, window._spec.simulation, (image.width(), image.height()))
    np.testing.assert_allclose(polyline, expected.polyline_object_m, atol=1e-12)
    # and, independently, the line the pixels came from: within a pixel's footprint (~2.4 mm
    # at this quarter resolution, plus a widget pixel's rounding)
    assert np.abs(polyline[:, 1] - 0.02).max() < 3e-3
    np.testing.assert_allclose(polyline[[0, -1], 0], [-0.04, 0.04], atol=3e-3)
    # the overlay shows the accepted stroke, in the image's coordinates
    np.testing.assert_allclose(view.overlay, expected.pixels_rgb)
    view.grab()

    # Record hands the simulator the drawn polyline at the chosen speed and pressure
    controls.speed_box.setValue(40.0)
    controls.pressure_box.setValue(1.5)
    handed = []
    real_take = main_window_module.open_simulated_take

    def take(base, stroke, speed_m_s, polyline_object_m=None, pressure=1.0):
        # a real cell: the path is on the object
        spec = real_take(base, stroke, speed_m_s, polyline_object_m, pressure)
        handed.append(spec.simulation)
        raise ThermoTeachError("the test stops the take here")

    monkeypatch.setattr(main_window_module, "open_simulated_take", take)
    with qtbot.waitSignal(window.source_opened, timeout=60000) as failed:
        assert window.start_recording()
        assert not view.drawing_enabled  # no drawing while a take is under way
    assert failed.args == [False]
    assert len(handed) == 1
    config = handed[0]
    assert config.stroke == "polyline" and config.speed_m_s == pytest.approx(0.04)
    assert config.pressure == pytest.approx(1.5)
    np.testing.assert_allclose(np.asarray(config.polyline_object_m), expected.polyline_object_m, atol=1e-12)
    assert dialogs == [("Cannot start the simulated stroke", "the test stops the take here")]
    # the preview comes back, with the drawing still chosen and drawable again
    qtbot.waitUntil(lambda: window.session.sensor is not None and not window.is_opening, timeout=60000)
    window.set_playing(False)
    assert controls.stroke == "polyline" and view.overlay is not None and view.drawing_enabled

    # Clear drawing: back to a preset, no overlay
    controls.clear_drawing_button.click()
    assert controls.stroke_box.findData("polyline") == -1 and controls.stroke != "polyline"
    assert controls.drawn_polyline_object_m is None and view.overlay is None


def test_bad_drawings_are_errors_and_discarded(qtbot, make_window, dialogs):
    window = make_window(LiveSession(None), autostart=False)
    window.resize(1600, 700)
    open_small_cell(qtbot, window)
    view = window.views.rgb_view.image_view
    controls = window.controls
    # 12 mm on the plate: too short
    draw_on_object(qtbot, window, [[0.0, 0.0], [0.006, 0.0], [0.012, 0.0]])
    assert len(dialogs) == 1 and dialogs[0][0] == "Cannot use the drawing"
    assert "draw at least 20 mm" in dialogs[0][1]
    assert controls.stroke_box.findData("polyline") == -1 and view.overlay is None
    # a good one, then one over the table only: the error leaves the good one in place
    draw_on_object(qtbot, window, [[-0.05, 0.0], [0.05, 0.0]])
    good = controls.drawn_polyline_object_m
    assert good is not None and len(dialogs) == 1
    uv = project_cv2(np.array([[0.25, 0.0, 0.0], [0.30, 0.10, 0.0]]), window._spec.simulation)
    drag(qtbot, view, widget_points_of(view, uv))
    assert len(dialogs) == 2 and "does not touch the work object" in dialogs[1][1]
    assert controls.drawn_polyline_object_m == good and view.overlay is not None
    assert window.last_error == dialogs[1][1]


def test_no_drawing_on_a_recording(qtbot, make_window):
    window = make_window(LiveSession(None), autostart=False)
    with qtbot.waitSignal(window.source_opened, timeout=30000):
        window.open_source(fake_recording_spec, "fake recording")
    assert not window.views.rgb_view.image_view.drawing_enabled
    assert window.views.rgb_view.image_view.hint == ""
