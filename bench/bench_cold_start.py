"""Cold start of the app to its live preview (issue 10: within 5 s on these 2 cores).

Starts the operator window in a fresh Python process (the app's own configuration: the
simulated cell at half resolution, numba's disk cache warm as ``make setup`` leaves it; under
``xvfb-run`` the xcb platform with the Edit step's and the Teach step's 3D views, as the app
composes them on a desktop, else Qt's offscreen platform without them) and prints, from the process start, when the UI modules are
imported, the window is shown, the simulated cell is open and the first frame is on screen.
Each start is a new process; ``--runs`` of them (the first one also pays the OS file cache).

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python bench/bench_cold_start.py --runs 3

Results: ``docs/benchmarks.md``, section "Cold start".
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, tempfile, time
t0 = time.perf_counter()
marks = {}
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QApplication
from thermoteach_app.core.session import LiveSession
from thermoteach_app.ui.app import build_parser, make_cell_status, make_default_sensor, describe_default_source
from thermoteach_app.ui.app import make_cloud_view_factory, make_view_factory
from thermoteach_app.ui.main_window import MainWindow
from thermoteach_app.ui.settings import configure_application
from thermoteach_app.ui.theme import apply_theme
marks["imports"] = time.perf_counter() - t0
app = QApplication([sys.argv[0]])
configure_application(app)
apply_theme(app)
args = build_parser().parse_args(["--sessions", tempfile.mkdtemp()])
session = LiveSession(None)
window = MainWindow(
    session,
    status=make_cell_status(args),
    sessions_root=args.sessions,
    show_dialogs=False,
    view_factory=make_view_factory(),
    cloud_view_factory=make_cloud_view_factory(),
)
marks["3D views"] = float(window.cloud_view is not None)
window.show()
app.processEvents()
marks["window shown"] = time.perf_counter() - t0
window.source_opened.connect(lambda ok: marks.setdefault("source open", time.perf_counter() - t0))
def first_frame(frame, truth):
    if "first frame" not in marks:
        app.processEvents()  # the panes have painted it
        marks["first frame"] = time.perf_counter() - t0
        QTimer.singleShot(0, app.quit)
session.frame_changed.connect(first_frame)
window.open_source(lambda: make_default_sensor(args), describe_default_source(args))
QTimer.singleShot(120000, app.quit)
app.exec()
window.close()
session.close()
print("MARKS=" + json.dumps(marks))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    # with a display (xvfb-run) the window has its 3D views, as the app has; without, offscreen
    platform = "xcb" if os.environ.get("DISPLAY") else "offscreen"
    env = dict(os.environ, QT_QPA_PLATFORM=platform, PYTHONPATH=str(ROOT))
    print(f"Qt platform {platform}" + ("" if platform == "xcb" else " (no DISPLAY: no 3D views)"))
    runs = []
    for k in range(args.runs):
        out = subprocess.run(
            [sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
        )
        line = next((x for x in out.stdout.splitlines() if x.startswith("MARKS=")), None)
        if out.returncode != 0 or line is None:
            sys.exit(f"bench_cold_start: run {k + 1} failed:\n{out.stderr[-2000:]}")
        marks = json.loads(line[len("MARKS=") :])
        runs.append(marks)
        timed = {name: t for name, t in marks.items() if name != "3D views"}
        print(f"run {k + 1}: " + ", ".join(f"{name} {t:.2f} s" for name, t in timed.items()), flush=True)
    for name in runs[0]:
        if name == "3D views":
            print(f"3D views composed: {'yes' if runs[0][name] else 'no'}")
            continue
        vals = [r[name] for r in runs if name in r]
        print(f"{name:14s} median {statistics.median(vals):.2f} s (min {min(vals):.2f}, max {max(vals):.2f})")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; target: first frame within 5 s")


if __name__ == "__main__":
    main()
