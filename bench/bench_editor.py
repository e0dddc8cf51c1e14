"""Benchmark: the 3D path editor (run under Xvfb).

    QT_QPA_PLATFORM=xcb xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python bench/bench_editor.py

Targets (issue 10): a nudge re-plans, re-checks and redraws a 400-waypoint path within 50 ms;
the 3D view with 300k points redraws at 20 frames per second or more.

* **Nudge**: the Edit page over a take with a 300k-point cloud and a 419-waypoint path (a
  0.4 m S stroke resampled at 1 mm); one Right-arrow nudge of one waypoint as the page does it
  (core command -> IK of every waypoint -> checks -> the view's path meshes updated in place ->
  a render of the window), timed from the call to the end of the render; the autosave runs on
  a worker thread as in the app. While edits come the view draws the cloud's level of detail
  (at most ``INTERACTIVE_POINTS`` of its points) and the whole cloud once they pause: the
  still render is timed too. Also timed: the core alone (re-plan + re-check), the save alone,
  and the nudge with the cloud hidden.
* **Redraw**: the view orbiting its camera one degree per frame (the render window's own
  ``Render``), as the mouse drives it (the interaction's level of detail) and with the whole
  cloud, against a same-process baseline: a bare 300k-point mesh in VTK's off-screen
  window. The ratio (the view's cost over the bare mesh) stays comparable across machines and
  loads; the frame rates themselves are this machine's: VTK renders in software here (Mesa
  llvmpipe on 2 shared cores), and rasterizing 300k points takes seconds per frame under load,
  whatever draws them. The 20 frames per second target needs a GPU (or a desktop's OpenGL).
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
    p.add_argument("--nudges", type=int, default=8)
    p.add_argument("--frames", type=int, default=5)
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
    from thermoteach_app.ui.path_view import PathView3D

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
    renderer = (
        next((line for line in vendor if "renderer string" in line.lower()), "?").split(":")[-1].strip()
    )
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"path: {len(path)} waypoints; cloud: {view.cloud.n_points} points; {renderer}; load {load}")
    mid = len(path) // 2

    # the core alone: re-plan (IK of every waypoint) and re-check
    core = PathEditSession(path)
    core.select([mid])
    t_core = []
    for k in range(40):
        t0 = time.perf_counter()
        core.execute(core.nudge_command("path", 1 if k % 2 == 0 else -1))
        t_core.append(time.perf_counter() - t0)
    print(f"re-plan + re-check (core):           {stats(t_core)}")
    t_save = []
    for _ in range(20):
        t0 = time.perf_counter()
        edit.save()
        t_save.append(time.perf_counter() - t0)
    print(f"autosave (robot_path.json, atomic):  {stats(t_save)}")

    # the page's nudge as the app does it: core, the path meshes updated in place, a render of
    # the view's window; the autosave runs on a worker thread (AutosaveWorker)
    saver = AutosaveWorker(edit)
    edit.select([mid])
    ren_win = view.plotter.ren_win

    def nudges(n: int) -> list[float]:
        out = []
        for k in range(n):
            app.processEvents()
            t0 = time.perf_counter()
            page.nudge("path", 1 if k % 2 == 0 else -1)
            out.append(time.perf_counter() - t0)
        return out

    print(
        f"nudge, whole (core + meshes + render, cloud coarse while editing): {stats(nudges(args.nudges))}  "
        "[target 50 ms]"
    )
    # the series paused: the view draws the whole cloud again (PathView3D.end_interaction)
    t_still = []
    for _ in range(5):
        nudges(1)
        t0 = time.perf_counter()
        view.end_interaction()
        t_still.append(time.perf_counter() - t0)
    print(f"the still render after a series (the whole cloud):   {stats(t_still)}")
    view.set_layer("object", False)
    print(f"nudge, the same without the cloud:                   {stats(nudges(args.nudges))}")
    view.set_layer("object", True)
    view.end_interaction()

    def fps(render, camera, frames: int) -> float:
        render()
        t0 = time.perf_counter()
        for _ in range(frames):
            camera.Azimuth(1.0)
            render()  # the render window's own Render(): pyvista's render() may skip a frame
        return frames / (time.perf_counter() - t0)

    view_fps = fps(ren_win.Render, view.plotter.renderer.GetActiveCamera(), args.frames)
    # an orbit as the mouse drives it: VTK's StartInteractionEvent swaps in the coarse cloud
    view.begin_interaction()
    lod_fps = fps(ren_win.Render, view.plotter.renderer.GetActiveCamera(), args.frames)
    view.end_interaction()
    import pyvista as pv

    base = pv.Plotter(off_screen=True, window_size=tuple(ren_win.GetSize()))
    cloud = pv.PolyData(take.scene.object_points_m)
    cloud["t"] = take.scene.object_temperature_c
    base.add_mesh(cloud, scalars="t", point_size=4, show_scalar_bar=False)
    base.camera_position = view.plotter.camera_position
    base_fps = fps(base.ren_win.Render, base.renderer.GetActiveCamera(), args.frames)
    base.close()
    print(
        f"redraw of the view, camera orbit, interactive ({view.cloud_lod.n_points} points drawn): "
        f"{lod_fps:7.2f} frames/s  [target 20]"
    )
    print(f"redraw of the view, camera orbit, the whole cloud: {view_fps:7.2f} frames/s")
    print(f"baseline: one bare 300k-point mesh, VTK:   {base_fps:7.2f} frames/s (this machine's floor)")
    print(f"the view's cost over the bare mesh:        {base_fps / view_fps:7.2f} x")
    while saver.busy:
        app.processEvents()
        time.sleep(0.01)
    saver.flush()
    page.disconnect_model()
    page.close()
    QCoreApplication.processEvents()
    return 0


if __name__ == "__main__":
    sys.exit(main())
