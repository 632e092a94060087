"""One camera for every picture: MuJoCo's free camera of the Fetch tasks, in world coordinates.

Gymnasium-Robotics renders the Fetch scenes from a free camera 2.5 m from ``(1.3, 0.75, 0.55)``
at azimuth 132 and elevation -14 degrees; the meshcat view and the GIFs use the same one, so
the 3-D view opens where the MuJoCo frames look.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Camera:
    """A look-at camera in MuJoCo's free-camera parameters.

    Attributes:
        lookat: The point looked at ``(3,)``.
        distance: Metres from it.
        azimuth: Degrees about +z (MuJoCo's convention).
        elevation: Degrees above the horizontal (negative looks down).
        fovy: Vertical field of view in degrees (MuJoCo's default 45).
    """

    lookat: tuple[float, float, float] = (1.3, 0.75, 0.55)
    distance: float = 2.5
    azimuth: float = 132.0
    elevation: float = -14.0
    fovy: float = 45.0

    @property
    def forward(self) -> NDArray[np.float64]:
        """Unit viewing direction ``(3,)``."""
        az, el = np.radians(self.azimuth), np.radians(self.elevation)
        return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])

    @property
    def position(self) -> NDArray[np.float64]:
        """The camera's world position ``(3,)``: ``lookat - distance * forward``."""
        out: NDArray[np.float64] = np.asarray(self.lookat) - self.distance * self.forward
        return out


#: The view of all four tasks (Gymnasium-Robotics' Fetch default, a little closer).
FETCH_CAMERA = Camera(distance=2.2)
