"""The array types every layer names: float64 numpy arrays of any shape.

`Array` is the general one; `Vector` (n,) and `Matrix` (n, m) say the rank a function
expects, for the reader (numpy's typing does not check shapes).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Nanoseconds = NDArray[np.int64]
"""int64 times in nanoseconds (ROS 2 stamps and durations)."""
