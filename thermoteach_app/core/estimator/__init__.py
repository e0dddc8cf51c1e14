"""Contact estimator (paper modules 2-3): the surface Laplacian, anchors, regions, the pipeline.

The public names are imported on first use (:mod:`thermoteach_app.core._lazy`): importing
``estimator.config`` alone does not load scipy and the compiled kernels.
"""

from __future__ import annotations

from thermoteach_app.core._lazy import lazy_exports

_LAPLACIAN = "thermoteach_app.core.estimator.laplacian"
_EXPORTS = {
    "DEFAULT_RADIUS_M": _LAPLACIAN,
    "LaplacianConfig": _LAPLACIAN,
    "LaplacianStencil": _LAPLACIAN,
    "build_laplacian_stencil": _LAPLACIAN,
    "surface_laplacian": _LAPLACIAN,
    "taylor_exponents": _LAPLACIAN,
    "Anchor": "thermoteach_app.core.estimator.anchors",
    "find_anchor": "thermoteach_app.core.estimator.anchors",
    "METHODS": "thermoteach_app.core.estimator.config",
    "EstimatorConfig": "thermoteach_app.core.estimator.config",
    "ContactEstimator": "thermoteach_app.core.estimator.pipeline",
    "ContactPoint": "thermoteach_app.core.estimator.pipeline",
    "estimate_contact_path": "thermoteach_app.core.estimator.source",
    "thin_contact_path": "thermoteach_app.core.estimator.source",
}
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
