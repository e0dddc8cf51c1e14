"""Contact estimator (paper modules 2-3); for now the surface Laplacian ("divergence")."""

from thermoteach_app.core.estimator.laplacian import (
    DEFAULT_RADIUS_M,
    LaplacianConfig,
    LaplacianStencil,
    build_laplacian_stencil,
    surface_laplacian,
    taylor_exponents,
)

__all__ = [
    "DEFAULT_RADIUS_M",
    "LaplacianConfig",
    "LaplacianStencil",
    "build_laplacian_stencil",
    "surface_laplacian",
    "taylor_exponents",
]

# The contact estimator (anchors, candidate regions, posterior) and its runner over a source.
from thermoteach_app.core.estimator.anchors import Anchor, find_anchor  # noqa: E402
from thermoteach_app.core.estimator.config import METHODS, EstimatorConfig  # noqa: E402
from thermoteach_app.core.estimator.pipeline import ContactEstimator, ContactPoint  # noqa: E402
from thermoteach_app.core.estimator.source import estimate_contact_path, thin_contact_path  # noqa: E402

__all__ += [
    "METHODS",
    "Anchor",
    "ContactEstimator",
    "ContactPoint",
    "EstimatorConfig",
    "estimate_contact_path",
    "find_anchor",
    "thin_contact_path",
]
