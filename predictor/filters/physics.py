"""The physics baseline's filter: :class:`predictor.filters.spin.SpinFilter` on the aerodynamic flight model.

dv/dt = -k_d (1 + d) |v| v + m x v - g_eff z: quadratic drag with a relative offset d of k_d adapted from the
frames, Magnus (m = k_m w), gravity less buoyancy (the identified constants of :mod:`predictor.constants`:
C_D 0.47, C_L 1.47, rho 1.18 kg/m^3). Same state layout as the spin filter (s, v, m, d) and the same bounce
handling, with the calibrated table's normal restitution. Used alone, it narrows its spin prior about the
horizontal direction of flight itself (``shape_prior``).
"""

from __future__ import annotations

import numpy as np

from ..constants import G_EFF, K_DRAG, TABLE_RESTITUTION
from .spin import SpinFilter, SpinFilterConfig, skew

#: the calibrated table's normal restitution, signed as eta_z (v_z+ = eta_z v_z-) [-]
TABLE_ETA_Z = -TABLE_RESTITUTION


class PhysicsFilter(SpinFilter):
    """:class:`~predictor.filters.spin.SpinFilter` with quadratic drag k_drag [1/m] and gravity less buoyancy g_eff
    [m/s^2] (see the module docstring); d is the relative offset of k_d."""

    default_shape_prior = True

    def __init__(self, config: SpinFilterConfig | None = None, k_drag: float = K_DRAG, g_eff: float = G_EFF) -> None:
        self.k_drag, self.g_eff = float(k_drag), float(g_eff)
        super().__init__(config or SpinFilterConfig(drag_sigma=0.3, drag_psd=0.001))
        self.eta_z = TABLE_ETA_Z

    def _accel(self, x: np.ndarray, after: bool) -> tuple[list[float], list[list[float]], list[float]]:
        v = x[3:6]
        sp = float(np.linalg.norm(v))
        k = self.k_drag * (1.0 + x[9])
        a = -k * sp * v + np.cross(x[6:9], v)
        a[2] -= self.g_eff
        A = skew(x[6:9]) - k * (sp * np.eye(3) + (np.outer(v, v) / sp if sp > 0.0 else 0.0))
        return a.tolist(), A.tolist(), (-self.k_drag * sp * v).tolist()

    def linear_params(self, x: np.ndarray, after: bool) -> tuple[float, float, float]:
        p = -self.k_drag * (1.0 + x[9]) * float(np.linalg.norm(x[3:6]))
        return p, p, -self.g_eff
