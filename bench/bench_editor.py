"""Benchmark: the 3D path editor (run under Xvfb).

    QT_QPA_PLATFORM=xcb xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python bench/bench_editor.py

Targets (issue 10): a nudge re-plans, re-checks and redraws a 400-waypoint path within 50 ms;
the 3D view with 300k points redraws at 20 frames per second or more.

* **Nudge**: the Edit page over a take with a 300k-point cloud and a 419-waypoint path (a
  0.4 m S stroke resampled at 1 mm); one Right-arrow nudge of one waypoint as the page does it
  (core command -> IK of every waypoint -> checks -> autosave into a session -> the view's path
  meshes updated in place -> render), timed from the call to the end of the render. Split:
  the core's re-plan + re-check alone, the autosave alone, and the whole nudge.
* Each is measured twice: in the view's own window under Xvfb (VTK's X/GLX render window),
  and with the view's redraw sent to a twin: VTK's off-screen render window holding the very
  same meshes (updated in place by the view), which is what the rendering itself costs. On
  this machine the GLX route of Xvfb costs about a second per frame whatever is drawn (a bare
  ``QtInteractor`` with one 300k-point mesh is as slow), so its figures measure the virtual
  display, not the view.
* **Redraw**: the same view orbiting its camera one degree per frame (render only), and with
  the cloud's 300k points and temperatures replaced every frame (a new take, or a live cloud:
  the arrays of the existing mesh, no actor rebuilt).

On this machine Xvfb renders with Mesa's software rasterizer on the CPU (llvmpipe), so the
redraw figures are a lower bound of what a desktop GPU gives.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def stats(times: list[float]) -> str:
    a = np.asarray(times) * 1e3
    return f"median {np.median(a):6.1f} ms, p90 {np.percentile(a, 90):6.1f} ms, max {a.max():6.1f} ms (n={len(a)})"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--points", type=int, default=300_000)
    p.add_argument("--nudges", type=int, default=40)
    p.add_argument("--frames", type=int, default=60)
    args = p.parse_args()
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
    from PySide6.QtCore import QCoreApplication
    from PySide6.QtWidgets import QApplication

    from tests.support.robot_paths import s_stroke_path, take_of
    from thermoteach_app.core.path_edit import PathEditSession
    from thermoteach_app.core.teach_processing import EditModel
    from thermoteach_app.core.teach_session import TeachSession
    from thermoteach_app.ui.autosave import AutosaveWorker
    from thermoteach_app.ui.edit_page import EditPage
    from thermoteach_app.ui.path_view import TEMPERATURE, PathView3D, _points

    app = QApplication([sys.argv[0]])
    path = s_stroke_path(n=80, length=0.4, spacing_m=0.001, chord_tolerance_m=None)
    take = take_of(path, n_cloud=args.points)
    model = EditModel()
    page = EditPage(model, view_factory=PathView3D)
    page.resize(1500, 850)
    page.show()
    for _ in range(20):
        app.processEvents()
    model.set(take)
    tmp = Path(tempfile.mkdtemp(prefix="thermoteach-bench-"))
    session = TeachSession.create(tmp)
    edit = PathEditSession(path, session=session)
    page.set_edit(edit)
    view = page.view
    vendor = view.plotter.ren_win.ReportCapabilities().splitlines()
    renderer = next((line for line in vendor if "renderer string" in line.lower()), "?").split(":")[-1].strip()
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"path: {len(path)} waypoints; cloud: {view.cloud.n_points} points; {renderer}; load {load}")
    mid = len(path) // 2

    # the core alone: re-plan (IK of every waypoint) and re-check
    core = PathEditSession(path)
    core.select([mid])
    t_core = []
    for k in range(args.nudges):
        t0 = time.perf_counter()
        core.execute(core.nudge_command("path", 1 if k % 2 == 0 else -1))
        t_core.append(time.perf_counter() - t0)
    print(f"re-plan + re-check (core):           {stats(t_core)}")
    t_save = []
    for _ in range(args.nudges):
        t0 = time.perf_counter()
        edit._autosave()
        t_save.append(time.perf_counter() - t0)
    print(f"autosave (robot_path.json, atomic):  {stats(t_save)}")

    # the page's nudge: core, then the path meshes updated in place and a render; the autosave
    # runs on a worker thread as in the app (AutosaveWorker)
    saver = AutosaveWorker(edit)
    edit.select([mid])
    import pyvista as pv

    twin = pv.Plotter(off_screen=True, window_size=(view.plotter.width(), view.plotter.height()))
    # the same meshes (updated in place by the view) in VTK's off-screen window: what rendering
    # itself costs, without this machine's X/GLX route
    twin.set_background("#6b7080", top="#2e3138")
    twin.add_mesh(view.cloud, scalars=TEMPERATURE, cmap="inferno", point_size=4)
    twin.add_mesh(view.contacts, color="yellow", point_size=8, render_points_as_spheres=True)
    twin.add_mesh(view.path_line, scalars="colour", rgb=True, line_width=6, render_lines_as_tubes=True)
    twin.add_mesh(view.axes_mesh, color="white", line_width=2)
    twin.add_mesh(view.waypoints, scalars="colour", rgb=True, point_size=7, render_points_as_spheres=True)
    twin.camera_position = view.plotter.camera_position
    twin.render()
    on_screen = view.plotter.render
    for label, render, nudges, frames in (
        ("on-screen Xvfb window (GLX)", on_screen, max(3, args.nudges // 8), max(3, args.frames // 12)),
        ("off-screen VTK window", twin.render, args.nudges, args.frames),
    ):
        view.plotter.render = render  # the view's own redraw goes there
        cam = twin.camera if render is twin.render else view.plotter.camera
        t_nudge = []
        for k in range(nudges):
            app.processEvents()
            t0 = time.perf_counter()
            page.nudge("path", 1 if k % 2 == 0 else -1)
            t_nudge.append(time.perf_counter() - t0)
        print(f"[{label}] nudge (core + meshes + redraw): {stats(t_nudge)}  [target 50 ms]")
        render()
        t0 = time.perf_counter()
        for _ in range(frames):
            cam.Azimuth(1.0)
            render()
        orbit = frames / (time.perf_counter() - t0)
        print(f"[{label}] redraw, camera orbit:        {orbit:7.1f} frames/s  [target 20]")
        rng = np.random.default_rng(1)
        base = take.scene.object_points_m
        clouds = [base + rng.normal(0, 1e-4, base.shape) for _ in range(2)]
        t0 = time.perf_counter()
        for f in range(frames):
            view.cloud.copy_from(_points(clouds[f % 2]))
            view.cloud.point_data[TEMPERATURE] = take.scene.object_temperature_c
            cam.Azimuth(1.0)
            render()
        update = frames / (time.perf_counter() - t0)
        print(f"[{label}] redraw, new 300k arrays/frame:{update:7.1f} frames/s")
    view.plotter.render = on_screen
    while saver.busy:
        app.processEvents()
        time.sleep(0.01)
    saver.flush()
    twin.close()
    page.disconnect_model()
    page.close()
    QCoreApplication.processEvents()
    return 0


if __name__ == "__main__":
    sys.exit(main())
