"""Benchmark: a calibration session that follows the coverage hints against the simulator's true rig.

For each seed, a guided session (the simulated technician moves the board where the wizard's
coverage model asks, step by step: RGB, thermal, extrinsics; touch points on the first
extrinsics views) and, for comparison, a session of random poses seen by all three sensors
(``simulate --calibration-session --poses random``) are calibrated with
``CalibrationSession.compute``. Printed per session: reprojection error of the estimated rig
over a 17 x 13 grid spanning each camera's whole image at the working distance (1 m;
intrinsics and extrinsics together), the error of ``T_sensor_rgb`` / ``T_sensor_thermal``, and
the robot registration's error over the 3D sensor's field of view at 1 m.

Targets (issue 11): <= 0.5 px RGB and thermal over the whole image, <= 1 mm and <= 0.1 degrees
extrinsic, <= 0.5 mm robot registration.

Run: ``.venv/bin/python bench/bench_calibration_coverage.py [--seeds 0 1 2] [--views 30] [--scale 0.5]``
"""

from __future__ import annotations

import argparse
import time

from thermoteach_app.core.calibration.evaluate import rig_error
from thermoteach_app.core.calibration.guided import guided_session
from thermoteach_app.core.calibration.simulate import simulated_session


def _row(label: str, seed: int, n: int, err, seconds: float) -> str:
    f = err.field
    return (
        f"| {label} | {seed} | {n} | {f['rgb'].max_px:.3f} | {f['rgb'].rms_px:.3f} | {f['thermal'].max_px:.3f} | "
        f"{f['thermal'].rms_px:.3f} | {err.translation_mm['rgb']:.3f} / {err.translation_mm['thermal']:.3f} | "
        f"{err.rotation_deg['rgb']:.3f} / {err.rotation_deg['thermal']:.3f} | {err.robot_mm:.3f} | {seconds:.0f} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--views", type=int, default=30)
    ap.add_argument(
        "--scale", type=float, default=0.5, help="RGB and 3D sensor resolution factor (default 0.5)"
    )
    ap.add_argument("--no-random", action="store_true", help="skip the random-pose comparison")
    args = ap.parse_args()
    print(
        "| poses | seed | views | RGB max px | RGB RMS px | thermal max px | thermal RMS px | "
        "translation mm (RGB / thermal) | rotation deg (RGB / thermal) | robot mm | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        t0 = time.perf_counter()
        session, rig, _ = guided_session(args.views, seed, rgb_scale=args.scale, depth_scale=args.scale)
        res = session.compute()
        print(
            _row(
                "guided", seed, len(session.views), rig_error(rig, session.rig(res)), time.perf_counter() - t0
            ),
            flush=True,
        )
        if not args.no_random:
            t0 = time.perf_counter()
            session, rig = simulated_session(args.views, seed, rgb_scale=args.scale, depth_scale=args.scale)
            res = session.compute()
            print(
                _row(
                    "random",
                    seed,
                    len(session.views),
                    rig_error(rig, session.rig(res)),
                    time.perf_counter() - t0,
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
