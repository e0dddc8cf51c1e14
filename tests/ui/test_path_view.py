"""The Edit step's 3D view (pyvistaqt under Xvfb): cloud by temperature, contacts by confidence, checked waypoints."""

import numpy as np
import pytest

from thermoteach_app.core.teach_processing import EditModel, EditScene, TakeResult

pytestmark = pytest.mark.gui3d


def make_result(n_obj=500, n_contacts=12, n_waypoints=20, failing=(3, 4), seed=0):
    rng = np.random.default_rng(seed)
    scene = EditScene(
        object_points_m=rng.uniform(-0.1, 0.1, (n_obj, 3)) * (1, 1, 0.01) + (0.5, 0.0, 0.0),
        object_temperature_c=22.0 + 5.0 * rng.random(n_obj),
        frame_index=7,
        contact_points_m=np.linspace((0.45, 0, 0), (0.55, 0, 0), n_contacts),
        contact_confidence=np.linspace(0.2, 0.9, n_contacts),
        waypoints_m=np.linspace((0.45, 0, 0.02), (0.55, 0, 0.02), n_waypoints),
        waypoint_ok=np.array([i not in failing for i in range(n_waypoints)]),
        failures={i: ["joint_jump: 0.4 rad > 0.3 rad"] for i in failing},
    )
    return TakeResult(None, None, None, scene)


@pytest.fixture
def view(qtbot):
    import pyvista

    from thermoteach_app.ui.path_view import PathView3D

    model = EditModel()
    with pyvista.VtkErrorCatcher(raise_errors=True):
        widget = PathView3D(model)
        qtbot.addWidget(widget)
        widget.resize(640, 480)
        widget.show()
        qtbot.waitExposed(widget)
        yield model, widget
        widget.close_view()


def test_actors_show_the_scene_and_are_updated_in_place(view):
    from thermoteach_app.ui.path_view import CONFIDENCE, FAIL_RGB, PASS_RGB, TEMPERATURE

    model, widget = view
    assert not widget.cloud_actor.visibility  # nothing yet
    actors = widget.plotter.renderer.actors.copy()
    meshes = (widget.cloud, widget.contacts, widget.waypoints)
    model.set(make_result())
    s = model.result.scene
    np.testing.assert_allclose(widget.cloud.points, s.object_points_m)
    np.testing.assert_allclose(widget.cloud.point_data[TEMPERATURE], s.object_temperature_c)
    assert widget.cloud_actor.mapper.scalar_range == pytest.approx(
        (s.object_temperature_c.min(), s.object_temperature_c.max())
    )
    np.testing.assert_allclose(widget.contacts.point_data[CONFIDENCE], s.contact_confidence)
    colours = widget.waypoint_colours()
    assert (colours[[3, 4]] == FAIL_RGB).all() and (np.delete(colours, [3, 4], axis=0) == PASS_RGB).all()
    # a second take: other sizes, same actors and meshes (nothing rebuilt)
    model.set(make_result(n_obj=800, n_contacts=5, n_waypoints=9, failing=(), seed=1))
    assert widget.plotter.renderer.actors == actors
    assert (widget.cloud, widget.contacts, widget.waypoints) == meshes
    assert widget.cloud.n_points == 800 and widget.waypoints.n_points == 9
    assert (widget.waypoint_colours() == PASS_RGB).all()
    assert not widget.failing_actor.visibility  # nothing fails now
    image = widget.plotter.screenshot(return_img=True)
    assert image.std() > 1.0  # something was drawn


def test_failing_waypoints_and_layer_toggles(view):
    model, widget = view
    model.set(make_result())
    np.testing.assert_allclose(widget.failing.points, model.result.scene.waypoints_m[[3, 4]])
    assert widget.failing_actor.visibility
    position = widget.plotter.camera_position
    widget.layer_boxes["path"].setChecked(False)
    assert not widget.line_actor.visibility and not widget.waypoint_actor.visibility
    assert not widget.failing_actor.visibility and widget.contact_actor.visibility
    assert widget.plotter.camera_position == position  # a toggle keeps the operator's view
    widget.set_layer("path", True)
    assert widget.layer_boxes["path"].isChecked() and widget.waypoint_actor.visibility


def test_selecting_a_failing_waypoint_in_the_list_marks_it(qtbot):
    from thermoteach_app.ui.edit_page import EditPage
    from thermoteach_app.ui.path_view import PathView3D

    model = EditModel()
    page = EditPage(model, view_factory=PathView3D)
    qtbot.addWidget(page)
    page.resize(900, 500)
    page.show()
    qtbot.waitExposed(page)
    try:
        model.set(make_result())
        assert page.failure_list.count() == 2
        assert page.failure_list.item(0).text() == "waypoint 3: joint_jump: 0.4 rad > 0.3 rad"
        with qtbot.waitSignal(page.waypoint_selected) as blocker:
            page.failure_list.setCurrentRow(1)
        assert blocker.args == [4]
        assert page.view.selected == 4 and page.view.marker_actor.visibility
        np.testing.assert_allclose(page.view.marker.points[0], model.result.scene.waypoints_m[4])
    finally:
        page.disconnect_model()


def test_the_main_window_composes_the_view_and_releases_it(qtbot, make_window):
    from tests.support.fakes import FakeSensor
    from thermoteach_app.core.session import LiveSession
    from thermoteach_app.ui.path_view import PathView3D

    window = make_window(LiveSession(FakeSensor(), source="fake"), autostart=False, view_factory=PathView3D)
    view = window.edit_page.view
    assert isinstance(view, PathView3D)
    window.tabs.setCurrentWidget(window.edit_page)
    window.edit_model.set(make_result())
    assert view.waypoints.n_points == 20 and window.edit_page.failure_list.count() == 2
    window.close()
    assert view._closed  # the plotter is closed with the window
    window.edit_model.set(make_result(seed=2))  # the closed view no longer listens


def test_the_cloud_is_drawn_coarser_while_the_view_moves(view, qtbot):
    from thermoteach_app.ui.path_view import INTERACTIVE_POINTS, STILL_DELAY_MS, TEMPERATURE

    model, widget = view
    n = 3 * INTERACTIVE_POINTS + 7
    model.set(make_result(n_obj=n))
    assert widget.cloud_actor.visibility and not widget.cloud_lod_actor.visibility
    # every 4th point (ceil(n / INTERACTIVE_POINTS)), with its temperature and the same colour range
    s = model.result.scene
    np.testing.assert_allclose(widget.cloud_lod.points, s.object_points_m[::4])
    np.testing.assert_allclose(widget.cloud_lod.point_data[TEMPERATURE], s.object_temperature_c[::4])
    assert widget.cloud_lod.n_points <= INTERACTIVE_POINTS
    assert widget.cloud_lod_actor.mapper.scalar_range == widget.cloud_actor.mapper.scalar_range
    # a camera interaction (VTK's own events, as a mouse drag sends them) swaps the two
    widget.plotter.iren.interactor.InvokeEvent("StartInteractionEvent")
    assert widget.interacting and widget.cloud_lod_actor.visibility and not widget.cloud_actor.visibility
    widget.plotter.iren.interactor.InvokeEvent("EndInteractionEvent")
    assert not widget.interacting and widget.cloud_actor.visibility and not widget.cloud_lod_actor.visibility
    # hiding the object layer hides both
    widget.begin_interaction()
    widget.layer_boxes["object"].setChecked(False)
    assert not widget.cloud_actor.visibility and not widget.cloud_lod_actor.visibility
    widget.layer_boxes["object"].setChecked(True)
    widget.end_interaction()
    # a small cloud is always drawn whole
    model.set(make_result(n_obj=500))
    widget.begin_interaction()
    assert widget.cloud_actor.visibility and not widget.cloud_lod_actor.visibility
    widget.end_interaction()
    assert STILL_DELAY_MS <= 500
