"""The paper's Tables 2 and 3 from a results CSV: one column per planner, the paper's
rows (means), plus the median and interquartile range the paper does not give.

Which runs a figure averages over: every metric is averaged over the runs where it is
defined.  Path metrics (l, l', w, beta, beta', n, n') exist only for runs that found a
path; t, m and the acceptance rate for every run that ended by itself (not for runs that
raised or hit the timeout, which have no measurement); the success rate counts every run.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

import numpy as np

#: (key, markdown label, LaTeX label, kind) in the paper's order; kind "pct" prints percent
TABLE_ROWS = (
    ("time_s", "t (s)", r"$t$ (s)", "num"),
    ("length_m", "l (m)", r"$l$ (m)", "num"),
    ("smoothed_length_m", "l' (m)", r"$l'$ (m)", "num"),
    ("waypoints", "w", r"$w$", "num"),
    ("searched", "m", r"$m$", "num"),
    ("success", "success rate", r"success rate", "pct"),
    ("acceptance_rate", "acceptance rate", r"acceptance rate", "pct"),
    ("max_turn_deg", "β (deg)", r"$\beta$ ($^\circ$)", "num"),
    ("smoothed_max_turn_deg", "β' (deg)", r"$\beta'$ ($^\circ$)", "num"),
    ("turns_over_45", "n", r"$n$", "num"),
    ("smoothed_turns_over_45", "n'", r"$n'$", "num"),
)
TABLE_KEYS = tuple(r[0] for r in TABLE_ROWS)


@dataclass
class Stat:
    n: int
    mean: float | None
    median: float | None
    q1: float | None
    q3: float | None

    @property
    def iqr(self):
        return None if self.q1 is None else self.q3 - self.q1


def stat(values) -> Stat:
    v = np.asarray([float(x) for x in values if x is not None], float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return Stat(0, None, None, None, None)
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return Stat(int(v.size), float(v.mean()), float(med), float(q1), float(q3))


@dataclass
class Summary:
    planners: list  # column order
    runs: dict  # planner -> number of rows
    failed: dict  # planner -> rows with status error/timeout
    stats: dict  # planner -> {key: Stat}

    def get(self, planner, key) -> Stat:
        return self.stats[planner][key]


def summarize(rows, planners=None) -> Summary:
    """Statistics per planner label (``planners`` picks and orders the columns)."""
    order = list(dict.fromkeys(r["planner"] for r in rows))
    if planners is not None:
        missing = [p for p in planners if p not in order]
        if missing:
            from ..errors import InputError

            raise InputError(f"no rows for planner(s) {', '.join(missing)} (have: {', '.join(order)})")
        order = list(planners)
    stats, runs, failed = {}, {}, {}
    for p in order:
        mine = [r for r in rows if r["planner"] == p]
        runs[p] = len(mine)
        failed[p] = sum(r.get("status") in ("error", "timeout") for r in mine)
        st = {}
        for key in TABLE_KEYS:
            if key == "success":
                st[key] = stat([1.0 if r.get("success") else 0.0 for r in mine])
            else:
                st[key] = stat([r.get(key) for r in mine])
        stats[p] = st
    return Summary(order, runs, failed, stats)


def fmt(x, kind="num") -> str:
    if x is None:
        return "-"
    if kind == "pct":
        return f"{100 * x:.2f} %"
    if x == 0:
        return "0"
    if abs(x) >= 1000:
        return f"{x:.0f}" if float(x).is_integer() else f"{x:.1f}"
    return f"{x:.4g}"


def _mean_cells(s: Summary, key, kind):
    return [fmt(s.get(p, key).mean, kind) for p in s.planners]


def _median_cells(s: Summary, key, kind):
    out = []
    for p in s.planners:
        st = s.get(p, key)
        out.append("-" if st.median is None else
                   f"{fmt(st.median, kind)} [{fmt(st.q1, kind)}, {fmt(st.q3, kind)}]")
    return out


def _md(header, body) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] + ["---:"] * (len(header) - 1)) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"


def markdown(s: Summary, which: str = "mean") -> str:
    """``which``: "mean" (the paper's table) or "median" (median [Q1, Q3])."""
    cells = _mean_cells if which == "mean" else _median_cells
    body = [[label] + cells(s, key, kind) for key, label, _, kind in TABLE_ROWS]
    body.append(["runs (failed)"] + [f"{s.runs[p]} ({s.failed[p]})" for p in s.planners])
    return _md(["metric"] + list(s.planners), body)


def to_csv(s: Summary) -> str:
    """Long format: one line per planner and metric, every statistic a column."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["metric", "label", "planner", "n", "mean", "median", "q1", "q3", "iqr"])
    for key, label, _, _ in TABLE_ROWS:
        for p in s.planners:
            st = s.get(p, key)
            w.writerow([key, label, p, st.n] + ["" if v is None else repr(float(v))
                                                 for v in (st.mean, st.median, st.q1, st.q3, st.iqr)])
    return buf.getvalue()


def _tex_escape(text: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                 ("$", r"\$"), ("{", r"\{"), ("}", r"\}")):
        text = text.replace(a, b)
    return text


def latex(s: Summary, caption: str = "Path planning results", label: str = "tab:results") -> str:
    """A booktabs table: the means, then the medians with [Q1, Q3]."""
    cols = "l" + "r" * len(s.planners)
    head = " & ".join(["Metric"] + [_tex_escape(p) for p in s.planners]) + r" \\"
    lines = [r"\begin{table}[htbp]", r"\centering", rf"\caption{{{_tex_escape(caption)}}}",
             rf"\begin{{tabular}}{{{cols}}}", r"\toprule", head, r"\midrule",
             r"\multicolumn{%d}{l}{\emph{mean}} \\" % (len(s.planners) + 1)]
    for key, _, tex, kind in TABLE_ROWS:
        lines.append(" & ".join([tex] + [_tex_escape(c) for c in _mean_cells(s, key, kind)]) + r" \\")
    lines += [r"\midrule", r"\multicolumn{%d}{l}{\emph{median [Q1, Q3]}} \\" % (len(s.planners) + 1)]
    for key, _, tex, kind in TABLE_ROWS:
        lines.append(" & ".join([tex] + [_tex_escape(c) for c in _median_cells(s, key, kind)]) + r" \\")
    lines += [r"\midrule", " & ".join(["runs (failed)"] + [f"{s.runs[p]} ({s.failed[p]})"
                                                             for p in s.planners]) + r" \\",
              r"\bottomrule", r"\end{tabular}", rf"\label{{{label}}}", r"\end{table}"]
    return "\n".join(lines) + "\n"
