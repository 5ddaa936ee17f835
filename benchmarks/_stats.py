"""Small helpers for benchmark summaries: medians and spreads, never single runs."""

from __future__ import annotations

import numpy as np


def spread(values) -> dict:
    v = np.asarray([x for x in values if x is not None], float)
    if v.size == 0:
        return {"n": 0, "median": float("nan"), "q1": float("nan"), "q3": float("nan"),
                "min": float("nan"), "max": float("nan")}
    return {"n": int(v.size), "median": float(np.median(v)), "q1": float(np.percentile(v, 25)),
            "q3": float(np.percentile(v, 75)), "min": float(v.min()), "max": float(v.max())}


def fmt(values, scale=1.0, digits=3) -> str:
    s = spread(values)
    if s["n"] == 0:
        return "n/a"
    f = f"{{:.{digits}f}}"
    return (f"{f.format(s['median'] * scale)} [IQR {f.format(s['q1'] * scale)}-{f.format(s['q3'] * scale)}, "
            f"min {f.format(s['min'] * scale)}, max {f.format(s['max'] * scale)}]")
