"""A study's table and plot: one row per member, its cost beside its errors, the Pareto front.

A row is a plain mapping (it is stored as JSON by the service and written as CSV locally):
``index, values, status, verdict, message, particles, steps, device, wall_time_s, run_time_s,
dp, errors{column: value}, pareto[columns], metric_error`` and, while the table is built,
``measured`` (the raw figures of :func:`engine.study.metrics.measure`).

Cost is ``run_time_s``: the member's time stepping, without the one-off kernel compilation
(which a warm worker does not pay again), as every error-against-run-time table here.
"""

from __future__ import annotations

import csv
import io
import math

from engine.study.members import member_label
from engine.study.metrics import COLUMNS, finish

COST = "run_time_s"


def member_row(index: int, values: dict, status: str, verdict: str | None = None,
               message: str = "", figures: dict | None = None, measured: dict | None = None,
               metric_error: str | None = None, **extra) -> dict:
    row = {"index": index, "label": member_label(values), "values": values, "status": status,
           "verdict": verdict, "message": message, "particles": None, "steps": None,
           "device": None, "wall_time_s": None, "run_time_s": None, "dp": None,
           "errors": {}, "pareto": [], "metric_error": metric_error, "measured": measured,
           **extra}
    row.update(figures or {})
    return row


def build_table(spec, rows: list[dict]) -> dict:
    """Errors of every measured row (cross-member ones included), the Pareto front of each
    error column; the raw measurements are dropped (a convergence series is large)."""
    kind = spec.metric.kind
    for r in rows:
        if r.get("measured") is not None and kind != "convergence":
            r["errors"] = {k: r["measured"].get(k) for k in COLUMNS[kind]}
    finish(spec.metric, rows)
    for key in COLUMNS[kind]:
        for r in pareto(rows, key):
            r["pareto"].append(key)
    for r in rows:
        r.pop("measured", None)
    return {"name": spec.name, "metric": kind, "fields": list(spec.sweep.fields),
            "columns": [{"key": k, "label": label, "unit": unit}
                        for k, (label, unit) in COLUMNS[kind].items()],
            "rows": rows}


def study_status(rows: list[dict]) -> str:
    """completed (every member measured), partial (some), failed (none)."""
    ok = [r for r in rows if r["status"] == "succeeded" and r.get("metric_error") is None]
    if len(ok) == len(rows):
        return "completed"
    return "partial" if ok else "failed"


def _point(r, key):
    e, c = r["errors"].get(key), r.get(COST)
    if e is None or c is None or not (math.isfinite(e) and math.isfinite(c)) or c <= 0:
        return None
    return c, e


def pareto(rows: list[dict], key: str) -> list[dict]:
    """Rows no other row beats on both cost and ``key``'s error (cheaper and not worse, or
    as cheap and better)."""
    pts = [(r, p) for r in rows if (p := _point(r, key)) is not None]
    return [r for r, (c, e) in pts
            if not any((c2 < c and e2 <= e) or (c2 <= c and e2 < e) for _, (c2, e2) in pts)]


def _groups(table) -> tuple[str, dict[str, list[dict]]]:
    """Lines of the plot: the rows that differ only in the first swept field (or
    ``resolution.dp`` when it is swept), ordered along it."""
    fields = table["fields"]
    along = "resolution.dp" if "resolution.dp" in fields else fields[0]
    groups: dict[str, list[dict]] = {}
    for r in table["rows"]:
        rest = {k: v for k, v in r["values"].items() if k != along}
        groups.setdefault(member_label(rest) or "all", []).append(r)
    for rows in groups.values():
        rows.sort(key=lambda r: _along_key(r["values"].get(along)))
    return along, groups


def _along_key(value):
    """Numbers by value, anything else after them by its text."""
    return (0, value, "") if isinstance(value, (int, float)) else (1, 0, str(value))


def plot_png(table: dict) -> bytes:
    """Error against run time, log axes, one panel per error column, one line per group,
    points labelled with the value along the line, the Pareto front circled."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = table["columns"]
    fig, axes = plt.subplots(1, len(cols), figsize=(4.2 * len(cols), 3.8), squeeze=False,
                             constrained_layout=True)
    along, groups = _groups(table)
    short = along.rsplit(".", 1)[-1]
    for ax, col in zip(axes[0], cols):
        for name, rows in groups.items():
            pts = [(p, r) for r in rows if (p := _point(r, col["key"])) is not None]
            if not pts:
                continue
            ax.plot([p[0] for p, _ in pts], [p[1] for p, _ in pts], "o-", label=name)
            for (c, e), r in pts:
                ax.annotate(f"{short}={r['values'].get(along)}", (c, e), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        front = sorted(p for r in table["rows"] if col["key"] in r["pareto"]
                       and (p := _point(r, col["key"])) is not None)
        if front:
            ax.plot(*zip(*front), "s", mfc="none", mec="k", ms=11, label="Pareto front")
        _log_axes(ax)
        ax.set_xlabel("run time (time stepping) [s]")
        ax.set_ylabel(f"{col['label']} [{col['unit']}]", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_lines():
            ax.legend(fontsize=7)
    fig.suptitle(f"{table['name']}: error against run time", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _log_axes(ax):
    """Log axes where the data allow (positive values), linear otherwise."""
    for line in ax.get_lines():
        if min(line.get_xdata(), default=1) <= 0 or min(line.get_ydata(), default=1) <= 0:
            return
    if not ax.get_lines():
        return
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):   # 1-2-5 labels: a sweep often spans under a decade
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def flat_rows(table: dict) -> tuple[list[str], list[dict]]:
    """Header and rows for a CSV or a printed table."""
    head = (["index", *table["fields"], "status", "particles", "steps", "device",
             "wall_time_s", "run_time_s"] + [c["key"] for c in table["columns"]]
            + ["pareto", "message"])
    out = []
    for r in table["rows"]:
        out.append({"index": r["index"], **{f: r["values"].get(f) for f in table["fields"]},
                    "status": r["status"], "particles": r["particles"], "steps": r["steps"],
                    "device": r["device"], "wall_time_s": r["wall_time_s"],
                    "run_time_s": r["run_time_s"],
                    **{c["key"]: r["errors"].get(c["key"]) for c in table["columns"]},
                    "pareto": " ".join(r["pareto"]),
                    "message": r.get("metric_error") or r.get("message") or ""})
    return head, out


def csv_text(table: dict) -> str:
    head, rows = flat_rows(table)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=head)
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def markdown(table: dict) -> str:
    head, rows = flat_rows(table)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_fmt(r[h]) for h in head) + " |" for r in rows]
    return "\n".join(lines) + "\n"
