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


#: The top of the Fetch table (``table0``: centre x, y, half-extents x, y, height z), as the
#: obstacle tasks place it.
TABLE_TOP = (1.375, 0.75, 0.25, 0.35, 0.4)

#: The elevation of the view: low enough that the arm above the work hides little of it.
FRAMING_ELEVATION = -25.0


def frame_points(
    points: NDArray[np.float64],
    azimuth: float,
    elevation: float = FRAMING_ELEVATION,
    fovy: float = 45.0,
    aspect: float = 1.0,
    fill: float = 0.88,
) -> Camera:
    """The camera at ``azimuth``/``elevation`` that looks at ``points``' box centre and just fits them all.

    Args:
        points: World points ``(N, 3)`` that must be in the picture.
        azimuth: Degrees about +z (MuJoCo's convention).
        elevation: Degrees above the horizontal.
        fovy: Vertical field of view, degrees.
        aspect: Width over height of the narrowest picture it serves (1: the square GIFs).
        fill: Share of the half-frame the farthest point may reach.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    lookat = (lo + hi) / 2
    probe = Camera(tuple(float(v) for v in lookat), 1.0, azimuth, elevation, fovy)  # type: ignore[arg-type]
    f = probe.forward
    right = np.cross(f, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    rel = points - lookat
    x, y, z = rel @ right, rel @ up, rel @ f
    tan_v = np.tan(np.radians(fovy) / 2) * fill
    need = np.maximum(np.abs(y) / tan_v, np.abs(x) / (tan_v * aspect)) - z  # depth along the view is D + z
    distance = float(max(need.max(), 0.3))
    return Camera(tuple(float(v) for v in lookat), distance, azimuth, elevation, fovy)  # type: ignore[arg-type]


#: Azimuths a view may take: from the robot's left or right, up to 60 degrees towards the front
#: (a view from the front looks into the arm, one from behind through the robot).
SIDE_AZIMUTHS: tuple[float, ...] = tuple(float(a) for a in (*range(90, 151, 5), *range(210, 271, 5)))


def side_azimuth(start: NDArray[np.float64], goal: NDArray[np.float64]) -> float:
    """Of :data:`SIDE_AZIMUTHS`, the one that looks most squarely across the line from ``start`` to ``goal``.

    Looking across the line puts the start and the goal left and right in the picture and the
    obstacle between them shows between them, instead of hiding the goal. Ties (and a start and
    goal on one vertical, as in some Reach episodes) go to Gymnasium-Robotics' default view.
    """
    d = np.asarray(goal, np.float64)[:2] - np.asarray(start, np.float64)[:2]
    if float(np.linalg.norm(d)) < 0.03:
        return FETCH_CAMERA.azimuth
    d /= np.linalg.norm(d)

    def score(az: float) -> tuple[float, float]:
        f = np.array([np.cos(np.radians(az)), np.sin(np.radians(az))])
        return (round(abs(float(f[0] * d[1] - f[1] * d[0])), 3), -abs(az - FETCH_CAMERA.azimuth))

    return max(SIDE_AZIMUTHS, key=score)
