"""``thermoteach-app``: start the operator window on the simulated cell or a recording.

Usage::

    thermoteach-app                          # the simulated teaching cell, looping
    thermoteach-app --recording DIR          # replay a recording folder instead
    thermoteach-app --config devices.toml    # the sensor of a device configuration (docs/devices.md)
    thermoteach-app --calibration rig.yaml   # show (and use) this calibration file
    thermoteach-app --sessions DIR           # create teaching sessions under DIR
    thermoteach-app --screenshot shot.png --quit-after 5    # headless screenshot, then quit

Exit codes: 0 ok; 2 (headless runs) the source could not be opened or the screenshot not written.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from thermoteach_app import __version__
from thermoteach_app.ui.sources import (
    LIVE_VIEW_SCALE,
    SourceSpec,
    open_device_config,
    open_recording,
    open_simulated_cell,
)

PROG = "thermoteach-app"
#: Seconds before the screenshot when ``--screenshot`` is given without ``--quit-after``:
#: enough for the first frames of the simulator to arrive.
DEFAULT_SCREENSHOT_DELAY_S = 3.0


def build_parser() -> argparse.ArgumentParser:
    """The command-line options of the app."""
    p = argparse.ArgumentParser(prog=PROG, description="ThermoTeach operator window (live RGB-D-T view).")
    p.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    source = p.add_mutually_exclusive_group()
    source.add_argument(
        "--recording", type=Path, metavar="DIR", help="replay this recording folder instead of the simulator"
    )
    source.add_argument(
        "--config",
        type=Path,
        metavar="FILE.toml",
        help="open the sensor of this device configuration (simulated, replay or real; docs/devices.md)",
    )
    p.add_argument(
        "--calibration",
        type=Path,
        metavar="FILE.yaml",
        help="the calibration file in use (shown on the Calibrate step; default: the last one given)",
    )
    p.add_argument(
        "--sessions",
        type=Path,
        metavar="DIR",
        help="folder for new teaching sessions (default: the last one chosen, else the user's data folder)",
    )
    p.add_argument(
        "--open-session", type=Path, metavar="DIR", help="open this teaching session folder at start"
    )
    p.add_argument("--no-loop", action="store_true", help="play a recording once instead of looping it")
    p.add_argument(
        "--object",
        dest="object_name",
        metavar="NAME",
        help="simulated work object: plate, cylinder, freeform or a mesh file (default plate)",
    )
    p.add_argument(
        "--stroke", metavar="NAME", help="simulated stroke: line, arc, zigzag, spiral (default line)"
    )
    p.add_argument(
        "--scale",
        type=_positive_float,
        default=LIVE_VIEW_SCALE,
        help=f"resolution factor of the simulated 3D sensor and RGB camera (default {LIVE_VIEW_SCALE})",
    )
    p.add_argument(
        "--fps",
        type=_positive_float,
        metavar="HZ",
        help="frame rate of the simulation, or of a recording's replay (default: the source's own)",
    )
    p.add_argument(
        "--screenshot", type=Path, metavar="FILE", help="save a PNG of the window just before quitting"
    )
    p.add_argument(
        "--quit-after",
        type=_positive_float,
        metavar="SECONDS",
        help="quit this many seconds after the source is open",
    )
    return p


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def make_default_sensor(args: argparse.Namespace) -> SourceSpec:
    """The source the app starts on: ``--recording``, else ``--config``'s sensor, else the simulated cell (looping).

    Raises
    ------
    ThermoTeachError
        If the source cannot be opened (message names the file or option).
    """
    if args.recording is not None:
        return open_recording(args.recording, loop=not args.no_loop)
    if getattr(args, "config", None) is not None:
        return open_device_config(args.config)
    return open_simulated_cell(args.object_name, args.stroke, args.fps, args.scale)


def describe_default_source(args: argparse.Namespace) -> str:
    """What :func:`make_default_sensor` will open, for the status bar while it opens."""
    if args.recording is not None:
        return f"recording {args.recording}"
    if getattr(args, "config", None) is not None:
        return f"sensor of {args.config}"
    return "simulated cell"


def make_cell_status(args: argparse.Namespace):  # noqa: ANN201 - CellStatus, imported lazily
    """The status strip's model: the calibration (``--calibration``, else the last one), the robot (``--config``)."""
    from PySide6.QtCore import QSettings

    from thermoteach_app.core.cell_status import CellStatus, calibration_info, robot_info
    from thermoteach_app.ui.settings import CALIBRATION_FILE

    settings = QSettings()
    calibration = args.calibration
    if calibration is not None:
        settings.setValue(CALIBRATION_FILE, str(calibration.resolve()))
    else:
        saved = settings.value(CALIBRATION_FILE, "")
        calibration = Path(str(saved)) if saved else None
    robot = robot_info(None)
    if getattr(args, "config", None) is not None:
        from thermoteach_app.core.devices import load_device_config
        from thermoteach_app.errors import ThermoTeachError

        try:
            robot = robot_info(load_device_config(args.config))
        except ThermoTeachError:
            pass  # the source opener reports the bad file
    return CellStatus(calibration=calibration_info(calibration), robot=robot)


def make_view_factory():  # noqa: ANN201 - a callable or None
    """The Edit step's 3D view, or None where it cannot run (no OpenGL: the offscreen platform)."""
    from thermoteach_app.ui.gl_views import opengl_view

    return opengl_view("thermoteach_app.ui.path_view", "PathView3D")


def make_cloud_view_factory():  # noqa: ANN201 - a callable or None
    """The Teach step's live 3D view, or None where it cannot run (no OpenGL: the offscreen platform)."""
    from thermoteach_app.ui.gl_views import opengl_view

    return opengl_view("thermoteach_app.ui.cloud_view", "LiveCloudView")


def display_problem(environ: Mapping[str, str], platform: str) -> str | None:
    """Why the app cannot open a window here (no display on Linux), or None.

    Qt's offscreen or minimal platforms (``QT_QPA_PLATFORM``) need no display; an X11 or
    Wayland session is found by ``DISPLAY`` or ``WAYLAND_DISPLAY``.
    """
    qpa = environ.get("QT_QPA_PLATFORM", "").split(":")[0]
    if not platform.startswith("linux") or qpa in ("offscreen", "minimal", "vnc", "eglfs", "linuxfb"):
        return None
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return None
    return (
        "no display to open the window on (DISPLAY and WAYLAND_DISPLAY are not set): start it "
        "in a desktop session, or on a virtual screen with `xvfb-run -a thermoteach-app`"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the app; returns the exit code.

    The window opens at once; the source opens on a worker thread (the simulator takes a few
    seconds to set up). ``--quit-after`` counts from the moment the source is open.
    """
    args = build_parser().parse_args(argv)
    headless = args.screenshot is not None or args.quit_after is not None
    problem = display_problem(os.environ, sys.platform)
    if problem is not None:
        # Qt would abort with a misleading message about its xcb plugin instead
        print(f"{PROG}: {problem}", file=sys.stderr)
        return 2

    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication

    from thermoteach_app.core.session import LiveSession
    from thermoteach_app.ui.main_window import MainWindow
    from thermoteach_app.ui.settings import configure_application
    from thermoteach_app.ui.theme import apply_theme

    app = QApplication.instance() or QApplication([PROG])
    configure_application(app)
    app.setApplicationVersion(__version__)
    apply_theme(app)

    session = LiveSession(None)
    window = MainWindow(
        session,
        fps=args.fps,
        show_dialogs=not headless,
        status=make_cell_status(args),
        sessions_root=args.sessions,
        view_factory=make_view_factory(),
        cloud_view_factory=make_cloud_view_factory(),
    )
    result = {"rc": 0}

    def finish() -> None:
        if args.screenshot is not None and result["rc"] == 0:
            result["rc"] = save_screenshot(window, args.screenshot)
        window.close()
        app.quit()

    def on_source_opened(ok: bool) -> None:
        if not ok:
            print(f"{PROG}: error: {window.last_error}", file=sys.stderr)
            if headless:
                result["rc"] = 2
                QTimer.singleShot(0, finish)
                return
        quit_after = args.quit_after or (DEFAULT_SCREENSHOT_DELAY_S if args.screenshot is not None else None)
        if quit_after is not None:
            QTimer.singleShot(int(quit_after * 1000), finish)

    window.source_opened.connect(on_source_opened)
    window.show()
    if args.open_session is not None:
        window.open_session(args.open_session)
        if window.is_processing:
            window.take_processed.connect(lambda _r: on_source_opened(window.last_error is None))
        else:
            on_source_opened(False)
    else:
        window.open_source(lambda: make_default_sensor(args), describe_default_source(args))
    try:
        app.exec()
    finally:
        window.close()
        session.close()
    return result["rc"]


def save_screenshot(window, path: Path) -> int:
    """Write a PNG of ``window``; returns 0, or 2 with a message on stderr if it cannot be written."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"{PROG}: error: {path.parent}: cannot create the folder ({exc.strerror})", file=sys.stderr)
        return 2
    if not window.grab().save(str(path), "PNG"):
        print(f"{PROG}: error: {path}: could not write the screenshot", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
