"""Steps read off a run's time series: a swing ends at each stance change (a touchdown)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from scenarios.metrics import stance_changes


def swing_times(ts: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(touchdown time, swing time) per step: the time between consecutive stance changes. The
    first touchdown has no swing time: the run starts standing, not at a touchdown."""
    t = ts["t"].to_numpy(dtype=float)[stance_changes(ts)]
    return t[1:], np.diff(t)
