"""ThermoTeach core: Qt-free data model, fusion, simulation, estimation, calibration and robot path.

Nothing in this package imports Qt or any GUI toolkit (checked by import-linter and a test).

The public names below are imported on first use (PEP 562), so that importing one submodule
(the app's status model, say) does not pull in scipy and the estimator: the app's cold start.
"""

from __future__ import annotations

from thermoteach_app.core._lazy import lazy_exports

#: public name -> the module that defines it
_EXPORTS = {
    "CameraModel": "thermoteach_app.core.geometry",
    "Transform": "thermoteach_app.core.geometry",
    "Frame": "thermoteach_app.core.frames",
    "FrameTruth": "thermoteach_app.core.frames",
    "FusedCloud": "thermoteach_app.core.frames",
    "Label": "thermoteach_app.core.frames",
    "Rig": "thermoteach_app.core.frames",
    "StrokeTruth": "thermoteach_app.core.frames",
    "LaplacianConfig": "thermoteach_app.core.estimator.laplacian",
    "LaplacianStencil": "thermoteach_app.core.estimator.laplacian",
    "build_laplacian_stencil": "thermoteach_app.core.estimator.laplacian",
    "surface_laplacian": "thermoteach_app.core.estimator.laplacian",
    "segment": "thermoteach_app.core.segmentation",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
