"""Compile (or load from numba's disk cache) every compiled kernel before a user waits on it.

The fusion, the surface Laplacian and the estimator's point selection are numba kernels with
``cache=True``: the first process on a machine compiles them (about 35 s of CPU on these
2 cores), every later one loads them from the cache (``__pycache__`` beside the sources, or
numba's user-wide cache directory where that is not writable). :func:`warm_kernels` runs the
real chain once on a small simulated take, so the kernels are compiled for the array types the
product uses, and reports per kernel whether it was loaded or compiled. ``make setup`` runs it
(``python -m thermoteach_app.core.warmup``); a test runs it in two fresh processes and checks
that the second one compiles nothing.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

#: Modules holding numba dispatchers.
KERNEL_MODULES = (
    "thermoteach_app.core.fusion.kernels",
    "thermoteach_app.core.estimator._laplacian_kernels",
    "thermoteach_app.core.estimator._select_kernels",
)


@dataclass(frozen=True)
class KernelUse:
    """How one kernel was obtained in this process.

    Attributes
    ----------
    name:
        ``module.function``.
    signatures:
        Compiled signatures in this process (0: not used by the warm-up).
    cache_hits, cache_misses:
        Signatures loaded from numba's disk cache, and compiled (a miss).
    """

    name: str
    signatures: int
    cache_hits: int
    cache_misses: int


def kernel_uses() -> list[KernelUse]:
    """The numba dispatchers of :data:`KERNEL_MODULES` and their cache statistics so far."""
    import importlib

    from numba.core.registry import CPUDispatcher

    out = []
    for mod_name in KERNEL_MODULES:
        mod = importlib.import_module(mod_name)
        for attr, obj in sorted(vars(mod).items()):
            if isinstance(obj, CPUDispatcher) and obj.__module__ == mod_name:
                stats = obj.stats
                out.append(
                    KernelUse(
                        f"{mod_name}.{attr}",
                        len(obj.signatures),
                        int(sum(stats.cache_hits.values())),
                        int(sum(stats.cache_misses.values())),
                    )
                )
    return out


def warm_kernels(progress: Callable[[str], None] | None = None) -> list[KernelUse]:
    """Run fusion, classical segmentation and every estimator method on a short simulated take.

    The take: the default simulated cell at half its resolution (the app's), the first 2.5 s
    of a line stroke (the finger touches after about 1 s). ``progress`` receives a short text per stage. Returns :func:`kernel_uses`.
    """
    from thermoteach_app.core.estimator.config import EstimatorConfig
    from thermoteach_app.core.estimator.pipeline import ContactEstimator
    from thermoteach_app.core.estimator.source import split_cloud
    from thermoteach_app.core.fusion import fuse_frame
    from thermoteach_app.core.segmentation import ClassicalSegmenter, segment
    from thermoteach_app.core.sensors.simulated.cell import SimulatedCell
    from thermoteach_app.core.sensors.simulated.config import SimulationConfig

    say = progress or (lambda _text: None)
    cell = SimulatedCell(SimulationConfig(depth_scale=0.5, rgb_scale=0.25, seconds=2.5, seed=1))
    segmenter = ClassicalSegmenter()
    estimators = [
        ContactEstimator(EstimatorConfig(method=m, anchor_method=a))
        for m, a in (("divergence", "fingertip"), ("spatiotemporal", "fingertip"), ("divergence", "ring"))
    ]
    n = 0
    while (frame := cell.read()) is not None:
        say(f"frame {frame.index}: fusion, segmentation, estimator")
        cloud = fuse_frame(frame, cell.rig)
        labels = segment(cloud, "classical", segmenter=segmenter)
        args = split_cloud(cloud, labels)
        for est in estimators:
            est.step(frame.index, frame.time_s, *args)
        n += 1
    for est in estimators:
        est.finish()
    say(f"{n} frames, {sum(e.stats.frames_with_touch for e in estimators)} touches")
    return kernel_uses()


def main() -> int:
    """Warm the kernels and print, per kernel, loaded from the cache or compiled."""
    t0 = time.perf_counter()
    uses = warm_kernels()
    used = [u for u in uses if u.signatures]
    compiled = [u for u in used if u.cache_misses]
    for u in used:
        state = "compiled" if u.cache_misses else "cached"
        print(f"{state:9s} {u.name} ({u.signatures} signature{'s' if u.signatures != 1 else ''})")
    print(
        f"{len(used)} kernels used, {len(compiled)} compiled, {len(used) - len(compiled)} loaded "
        f"from numba's cache, in {time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
