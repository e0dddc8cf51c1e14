"""Thermal and optical properties of the simulated work-object materials and of skin.

Numbers follow the method notes (``Physics for a realistic simulator``): thermal diffusivity
alpha (m^2/s), thermal effusivity e = sqrt(k rho c) (W s^0.5 / (m^2 K)) and emissivity. The
conductivity k = e sqrt(alpha) and the volumetric heat capacity rho c = e / sqrt(alpha) follow
from those two, so only the two quantities the notes give are stored.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

#: Effusivity of human skin, W s^0.5 / (m^2 K) (notes: about 1180).
SKIN_EFFUSIVITY = 1180.0
#: Emissivity of skin in the long-wave infrared (0.97 to 0.99 in the literature).
SKIN_EMISSIVITY = 0.98


@dataclass(frozen=True)
class Material:
    """A work-object material.

    Attributes
    ----------
    name:
        Key of the material (``"abs"``, ``"pla"``, ``"wood"``, ``"aluminium"``).
    diffusivity_m2_s:
        Thermal diffusivity alpha in m^2/s.
    effusivity:
        Thermal effusivity e = sqrt(k rho c) in W s^0.5 / (m^2 K).
    emissivity:
        Long-wave infrared emissivity of the surface (0..1); the rest is reflected ambient.
    rgb:
        Diffuse colour (0..1 per channel) used by the RGB rendering.
    """

    name: str
    diffusivity_m2_s: float
    effusivity: float
    emissivity: float
    rgb: tuple[float, float, float]

    @property
    def conductivity_w_mk(self) -> float:
        """Thermal conductivity k = e sqrt(alpha) in W/(m K)."""
        return self.effusivity * self.diffusivity_m2_s**0.5

    @property
    def heat_capacity_j_m3k(self) -> float:
        """Volumetric heat capacity rho c = e / sqrt(alpha) in J/(m^3 K)."""
        return self.effusivity / self.diffusivity_m2_s**0.5

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable description, with the derived k and rho c."""
        d = asdict(self)
        d["rgb"] = list(self.rgb)
        d["conductivity_w_mk"] = self.conductivity_w_mk
        d["heat_capacity_j_m3k"] = self.heat_capacity_j_m3k
        return d


#: The materials of the notes. Diffusivities: mid-range of the notes' intervals (ABS 1.2 to
#: 1.6e-7, pine across the grain 1.2 to 1.8e-7, aluminium 0.6 to 1.0e-4; PLA about 0.8e-7).
#: Emissivity: plastics 0.92 (notes: 0.9 to 0.95), planed wood 0.90, bare rolled aluminium 0.09
#: (reflects the room, as copper does on the calibration board).
MATERIALS: dict[str, Material] = {
    "abs": Material("abs", 1.3e-7, 540.0, 0.92, (0.86, 0.85, 0.80)),
    "pla": Material("pla", 0.8e-7, 420.0, 0.92, (0.20, 0.45, 0.80)),
    "wood": Material("wood", 1.5e-7, 320.0, 0.90, (0.76, 0.60, 0.40)),
    "aluminium": Material("aluminium", 0.8e-4, 24000.0, 0.09, (0.72, 0.73, 0.75)),
}


def get_material(name: str) -> Material:
    """The material called ``name`` (case-insensitive); a clear error for an unknown one."""
    key = name.lower()
    if key not in MATERIALS:
        raise ValueError(f"unknown material {name!r}: choose one of {sorted(MATERIALS)}")
    return MATERIALS[key]


def contact_temperature_c(
    skin_c: float, object_c: float, object_effusivity: float, skin_effusivity: float = SKIN_EFFUSIVITY
) -> float:
    """Interface temperature of two semi-infinite bodies brought into contact, degrees Celsius.

    T_c = (e_s T_s + e_o T_o) / (e_s + e_o), constant for as long as both bodies act as
    half-spaces (the dwell of a finger is far shorter than the time heat needs to cross it).

    >>> round(contact_temperature_c(33.0, 22.0, 540.0), 2)
    29.55
    """
    if object_effusivity <= 0 or skin_effusivity <= 0:
        raise ValueError("effusivities must be positive")
    return (skin_effusivity * skin_c + object_effusivity * object_c) / (skin_effusivity + object_effusivity)
