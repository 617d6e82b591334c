"""Tracking-error statistics."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def rms(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """Root mean square along the samples axis: (N, k) → (k,)."""
    return np.asarray(np.sqrt(np.mean(np.square(e), axis=0)), dtype=np.float64)
