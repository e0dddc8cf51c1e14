"""ThermoTeach core: Qt-free data model, fusion, simulation, estimation, calibration and robot path.

Nothing in this package imports Qt or any GUI toolkit (checked by import-linter and a test).
"""

from thermoteach_app.core.estimator.laplacian import (
    LaplacianConfig,
    LaplacianStencil,
    build_laplacian_stencil,
    surface_laplacian,
)
from thermoteach_app.core.frames import Frame, FrameTruth, FusedCloud, Label, Rig, StrokeTruth
from thermoteach_app.core.geometry import CameraModel, Transform
from thermoteach_app.core.segmentation import segment

__all__ = ["CameraModel", "Frame", "FrameTruth", "FusedCloud", "Label", "Rig", "StrokeTruth", "Transform"]
__all__ += ["segment"]
__all__ += ["LaplacianConfig", "LaplacianStencil", "build_laplacian_stencil", "surface_laplacian"]
