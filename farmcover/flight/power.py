"""Power a multirotor draws in level flight, as a function of its airspeed.

The form is the rotary-wing model of Y. Zeng, J. Xu and R. Zhang, "Energy Minimization for Wireless
Communication With Rotary-Wing UAV", IEEE Trans. Wireless Commun. 18(4):2329-2345, 2019, eq. (12), which
sums blade profile, induced and parasitic power::

    P(V) = P0 · (1 + 3 V² / U_tip²)                                  blade profile
         + Pi · (sqrt(1 + V⁴ / (4 v0⁴)) - V² / (2 v0²)) ** 0.5       induced
         + ½ · ρ · S_drag · V³                                       parasitic (S_drag = d0 · s · A)

with ``P0 + Pi = P_hover``, ``v0`` the mean induced velocity in hover and ``S_drag`` the equivalent flat-plate
drag area. It gives the U-shaped curve that measured multirotors show: power falls from hover as the
induced part drops with speed, then rises with the cube of speed. Climbing adds the work against gravity,
``m g v_z``; descending is counted at hover power (no credit taken for it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: sea-level air density of the ISA, kg/m³
AIR_DENSITY_KG_M3 = 1.225
GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class PowerModel:
    """Level-flight power of one multirotor (see the module docstring for the formula).

    Attributes:
        hover_power_w: power in hover, W.
        induced_fraction: share of hover power that is induced power (``Pi / P_hover``).
        induced_velocity_mps: mean induced velocity in hover, ``v0``.
        tip_speed_mps: rotor blade tip speed, ``U_tip``.
        drag_area_m2: equivalent flat-plate drag area of the airframe, ``S_drag``.
    """

    hover_power_w: float
    induced_fraction: float
    induced_velocity_mps: float
    tip_speed_mps: float
    drag_area_m2: float

    def power_w(self, airspeed_mps: ArrayLike) -> NDArray[np.float64] | float:
        """Power at ``airspeed_mps`` (scalar or array), W.

        >>> m = PowerModel(100.0, 0.75, 5.0, 100.0, 0.05)
        >>> float(m.power_w(0.0))
        100.0
        """
        v = np.asarray(airspeed_mps, dtype=np.float64)
        p0 = self.hover_power_w * (1.0 - self.induced_fraction)
        pi = self.hover_power_w * self.induced_fraction
        v0 = self.induced_velocity_mps
        ratio = v**2 / (2.0 * v0**2)
        induced = pi * np.sqrt(np.sqrt(1.0 + ratio**2) - ratio)
        profile = p0 * (1.0 + 3.0 * v**2 / self.tip_speed_mps**2)
        parasitic = 0.5 * AIR_DENSITY_KG_M3 * self.drag_area_m2 * v**3
        out = profile + induced + parasitic
        return float(out) if out.ndim == 0 else out

    def climb_power_w(self, mass_kg: float, climb_mps: float) -> float:
        """Power while climbing vertically at ``climb_mps``: hover power plus ``m g v_z``."""
        return self.hover_power_w + mass_kg * GRAVITY_MPS2 * climb_mps

    def best_endurance_speed_mps(self, max_speed_mps: float) -> float:
        """Airspeed of least power up to ``max_speed_mps`` (the bottom of the U), found on a 0.1 m/s grid."""
        v = np.arange(0.0, max_speed_mps + 1e-9, 0.1)
        return float(v[int(np.argmin(self.power_w(v)))])


def energy_wh(power_w: float, seconds: float) -> float:
    """``power_w · seconds`` in watt-hours."""
    return power_w * seconds / 3600.0


def hover_minutes(battery_wh: float, hover_power_w: float) -> float:
    """Minutes a battery lasts in hover."""
    return battery_wh * 60.0 / hover_power_w if hover_power_w > 0 else math.inf
