"""Array type aliases shared by the physics modules (a leaf: it imports no project module)."""
from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

#: An array of float64 values.
FloatArray: TypeAlias = npt.NDArray[np.float64]
#: One value (one configuration, the stepper) or an array of one shape (a batch).
FloatOrArray: TypeAlias = float | FloatArray
