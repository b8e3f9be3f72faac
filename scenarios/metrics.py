"""What a run measures (DESIGN.md section 7), computed from its time series."""

from __future__ import annotations

import numpy as np
import pandas as pd

from core_controller.robot import SIDES


def summarize(ts: pd.DataFrame, swing_durations: list[float], com_z_target: float, settle_time: float) -> dict[str, object]:
    """Figures of one run. The z_CoM band and CoM bounds are taken after `settle_time` (the start
    from a standing pose is not stepping yet)."""
    settled = ts[ts["t"] >= settle_time]
    if settled.empty:
        settled = ts
    start_xy = ts[["com_x", "com_y"]].iloc[0].to_numpy()
    excursion = np.hypot(settled["com_x"] - start_xy[0], settled["com_y"] - start_xy[1])
    swings = np.asarray(swing_durations, dtype=float)
    switches = int((ts["stance"].cat.codes.diff().fillna(0) != 0).sum())
    sim_time = float(ts["t"].iloc[-1] - ts["t"].iloc[0]) if len(ts) > 1 else 0.0
    grf_z = ts["grf_model_z"]
    figures: dict[str, object] = {
        "steps": len(swings),
        "stance_changes_in_timeseries": switches,
        "step_frequency": len(swings) / sim_time if sim_time > 0 else 0.0,
        "swing_time_mean": float(swings.mean()) if swings.size else float("nan"),
        "swing_time_std": float(swings.std()) if swings.size else float("nan"),
        "com_z_min": float(settled["com_z"].min()),
        "com_z_max": float(settled["com_z"].max()),
        "com_z_band": float(settled["com_z"].max() - settled["com_z"].min()),
        "com_z_target": com_z_target,
        "com_xy_max_excursion": float(excursion.max()),
        "com_x_min": float(settled["com_x"].min()),
        "com_x_max": float(settled["com_x"].max()),
        "com_y_min": float(settled["com_y"].min()),
        "com_y_max": float(settled["com_y"].max()),
        "com_vx_max_abs": float(settled["com_vx"].abs().max()),
        "com_vy_max_abs": float(settled["com_vy"].abs().max()),
        "com_vz_max_abs": float(settled["com_vz"].abs().max()),
        "grf_model_z_min": float(grf_z.min()),
        "grf_model_pulling_fraction": float((grf_z < 0).mean()),
        "settle_time": settle_time,
    }
    for side in SIDES:
        figures[f"grf_{side}_z_peak"] = float(ts[f"grf_{side}_z"].max())
    ticks = ts["tick_us"].to_numpy()
    figures["tick_us_median"] = float(np.median(ticks))
    figures["tick_us_p99"] = float(np.percentile(ticks, 99))
    return figures
