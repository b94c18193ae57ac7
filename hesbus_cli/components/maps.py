"""Measured maps on a rectilinear grid.

Interpolation is bilinear: exact at every grid point, linear between.
Outside the grid the value at the nearest edge is held (clamped); the
component using the map limits its operating range separately (an engine
never runs above its full-load torque), so clamping only ever fills thin
margins at the edges of the envelope.
"""

from __future__ import annotations

import numpy as np


class Grid2D:
    """z(x, y) on the grid ``x`` × ``y`` (both strictly increasing)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, z: np.ndarray):
        self.x = np.asarray(x, dtype=float)
        self.y = np.asarray(y, dtype=float)
        self.z = np.asarray(z, dtype=float)
        assert self.z.shape == (len(self.x), len(self.y))

    def __call__(self, xq, yq):
        x, y, z = self.x, self.y, self.z
        xq = np.clip(np.asarray(xq, dtype=float), x[0], x[-1])
        yq = np.clip(np.asarray(yq, dtype=float), y[0], y[-1])
        i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, len(x) - 2)
        j = np.clip(np.searchsorted(y, yq, side="right") - 1, 0, len(y) - 2)
        tx = (xq - x[i]) / (x[i + 1] - x[i])
        ty = (yq - y[j]) / (y[j + 1] - y[j])
        return ((1 - tx) * (1 - ty) * z[i, j] + tx * (1 - ty) * z[i + 1, j]
                + (1 - tx) * ty * z[i, j + 1] + tx * ty * z[i + 1, j + 1])


def interp_clamped(xq, x, y):
    """1-D linear interpolation, exact at the points, held at the ends."""
    return np.interp(xq, x, y)
