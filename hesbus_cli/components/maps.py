"""Measured maps on a rectilinear grid.

Interpolation is bilinear: exact at every grid point, linear between.
Outside the grid the value at the nearest edge is held (clamped); the
component using the map limits its operating range separately (an engine
never runs above its full-load torque), so clamping only ever fills thin
margins at the edges of the envelope.
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np


class Grid2D:
    """z(x, y) on the grid ``x`` × ``y`` (both strictly increasing)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, z: np.ndarray):
        self.x = np.asarray(x, dtype=float)
        self.y = np.asarray(y, dtype=float)
        self.z = np.asarray(z, dtype=float)
        assert self.z.shape == (len(self.x), len(self.y))

    def __call__(self, xq, yq):
        if isinstance(xq, float) and isinstance(yq, float):
            return self._scalar(xq, yq)
        x, y, z = self.x, self.y, self.z
        xq = np.clip(np.asarray(xq, dtype=float), x[0], x[-1])
        yq = np.clip(np.asarray(yq, dtype=float), y[0], y[-1])
        i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, len(x) - 2)
        j = np.clip(np.searchsorted(y, yq, side="right") - 1, 0, len(y) - 2)
        tx = (xq - x[i]) / (x[i + 1] - x[i])
        ty = (yq - y[j]) / (y[j + 1] - y[j])
        return ((1 - tx) * (1 - ty) * z[i, j] + tx * (1 - ty) * z[i + 1, j]
                + (1 - tx) * ty * z[i, j + 1] + tx * ty * z[i + 1, j + 1])

    def _scalar(self, xq: float, yq: float) -> float:
        """The same interpolation for one point, in plain floats (per-step loops)."""
        if not hasattr(self, "_xl"):
            self._xl, self._yl, self._zl = self.x.tolist(), self.y.tolist(), self.z.tolist()
        x, y, z = self._xl, self._yl, self._zl
        xq = min(max(xq, x[0]), x[-1])
        yq = min(max(yq, y[0]), y[-1])
        i = min(max(bisect_right(x, xq) - 1, 0), len(x) - 2)
        j = min(max(bisect_right(y, yq) - 1, 0), len(y) - 2)
        tx = (xq - x[i]) / (x[i + 1] - x[i])
        ty = (yq - y[j]) / (y[j + 1] - y[j])
        return ((1 - tx) * (1 - ty) * z[i][j] + tx * (1 - ty) * z[i + 1][j]
                + (1 - tx) * ty * z[i][j + 1] + tx * ty * z[i + 1][j + 1])

