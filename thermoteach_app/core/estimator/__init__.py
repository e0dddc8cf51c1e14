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
