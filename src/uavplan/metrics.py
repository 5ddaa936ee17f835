"""The paper's metrics, defined once (SPEC section 3) and used for every planner."""

from __future__ import annotations

import numpy as np

#: round-off allowance when counting turns "over 45 deg" (a right-angle grid gives exactly 45)
ANGLE_TOL = 1e-9

METRIC_KEYS = (
    "time_s", "smoothing_time_s", "total_time_s", "length_m", "smoothed_length_m", "waypoints",
    "searched", "success", "acceptance_rate", "max_turn_deg", "turns_over_45",
    "smoothed_max_turn_deg", "smoothed_turns_over_45", "max_yaw_change_deg",
)


def path_length(path) -> float:
    """Sum of Euclidean segment lengths."""
    p = np.asarray(path, float).reshape(-1, 3)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def turning_angles(path, dims: int = 3) -> np.ndarray:
    """Turning angle (deg) at each interior waypoint: the angle between the incoming and
    the outgoing direction (0 = straight on).  Zero-length segments are skipped; with
    ``dims=2`` the path is projected on the horizontal plane first (heading change)."""
    p = np.asarray(path, float).reshape(-1, 3)[:, :dims]
    if len(p) < 3:
        return np.zeros(0)
    d = np.diff(p, axis=0)
    L = np.linalg.norm(d, axis=1)
    d = d[L > 1e-9] / L[L > 1e-9, None]
    if len(d) < 2:
        return np.zeros(0)
    c = np.clip(np.einsum("ij,ij->i", d[:-1], d[1:]), -1.0, 1.0)
    return np.degrees(np.arccos(c))


def resample(path, spacing: float = 10.0) -> np.ndarray:
    """Points at arc length 0, spacing, 2 * spacing, ... along the path, plus its end."""
    p = np.asarray(path, float).reshape(-1, 3)
    if len(p) < 2:
        return p.copy()
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    if total == 0.0:
        return p[:1].copy()
    q = np.arange(0.0, total, spacing)
    if total - q[-1] > 1e-9:
        q = np.append(q, total)
    return np.column_stack([np.interp(q, s, p[:, a]) for a in range(3)])


def path_metrics(path, smoothed=None) -> dict:
    """Length, waypoint and turning metrics of a raw path and (optionally) its smoothed form."""
    path = np.asarray(path, float).reshape(-1, 3)
    t = turning_angles(path)
    yaw = turning_angles(path, dims=2)
    m = {
        "length_m": path_length(path),
        "waypoints": int(len(path)),
        "max_turn_deg": float(t.max()) if t.size else 0.0,
        "turns_over_45": int((t > 45.0 + ANGLE_TOL).sum()),
        "max_yaw_change_deg": float(yaw.max()) if yaw.size else 0.0,
        "smoothed_length_m": None,
        "smoothed_max_turn_deg": None,
        "smoothed_turns_over_45": None,
    }
    if smoothed is not None and len(smoothed):
        ts = turning_angles(resample(smoothed, 10.0))
        m["smoothed_length_m"] = path_length(smoothed)
        m["smoothed_max_turn_deg"] = float(ts.max()) if ts.size else 0.0
        m["smoothed_turns_over_45"] = int((ts > 45.0 + ANGLE_TOL).sum())
    return m


def compute_metrics(path, smoothed, *, success, time_s, smoothing_time_s, searched, attempts,
                    accepted) -> dict:
    """Every SPEC metric of one run (path metrics are None for a failed run)."""
    if success and len(path):
        m = path_metrics(path, smoothed)
    else:
        m = {k: None for k in ("length_m", "waypoints", "max_turn_deg", "turns_over_45",
                               "max_yaw_change_deg", "smoothed_length_m", "smoothed_max_turn_deg",
                               "smoothed_turns_over_45")}
    m.update(
        time_s=float(time_s),
        smoothing_time_s=float(smoothing_time_s),
        total_time_s=float(time_s + smoothing_time_s),
        searched=int(searched),
        success=bool(success),
        acceptance_rate=(float(accepted) / attempts) if attempts else None,
    )
    return {k: m[k] for k in METRIC_KEYS}
