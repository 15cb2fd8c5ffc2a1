"""A cheaper finiteness check for the control-rate inputs: 0 * x is 0 for every finite x and NaN for NaN and
+-inf, so one dot product with zeros tells whether an array has a non-finite value: one numpy call (~1-3 us
here) where `np.isfinite(values).all()` makes two (~2.5-6.6 us), on every field of every message at 1 kHz."""
from __future__ import annotations

import warnings

import numpy as np

# (0 * inf sets the invalid flag: that is the answer here, not a warning for the log)
warnings.filterwarnings("ignore", "invalid value encountered in dot", RuntimeWarning, __name__)

_ZEROS = np.zeros(256)


def all_finite(values) -> bool:
    """True if `values` (a 1-D float array, or a sequence numpy reads as one) has no NaN and no +-inf."""
    n = len(values)
    if n > _ZEROS.size:
        return bool(np.isfinite(values).all())
    try:
        return bool(np.dot(values, _ZEROS[:n]) == 0.0)
    except RuntimeWarning:  # (warnings made errors by the process: the warning is the answer)
        return False
