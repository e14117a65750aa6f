"""Named views of the unknown vector z = [X (3), theta, phi, psi, f_1 .. f_n]."""

from __future__ import annotations

import numpy as np


class UnknownsView:
    """Mixin for result objects holding ``z``: its position, Euler angles and tensions."""

    z: np.ndarray

    @property
    def position(self) -> np.ndarray:
        return self.z[:3]

    @property
    def euler(self) -> np.ndarray:
        return self.z[3:6]

    @property
    def tensions(self) -> np.ndarray:
        return self.z[6:]
