"""Reports of scored runs: Markdown tables, a CSV of every run, and PNG plots of the sweeps.

Tables aggregate over seeds: count exact as its worst seed and mean, the rates as means,
merges and duplicates as sums. The CSV keeps every run, so any other view can be made from it.
"""
from __future__ import annotations

import csv
import json
import math
import os
from collections import defaultdict
from typing import Iterable, Mapping, Sequence

from .metrics import METRICS
from .suite import Suite

#: Columns of the CSV, in order.
CSV_FIELDS = ("group", "case", "x", "seed", "method", "sensors", "people", "frames", "truth",
              "count_exact_rate", "count_mae", "moda", "mota", "idf1", "precision", "recall",
              "false_merges", "duplicates", "rmse", "switches", "switches_per_person_min",
              "person_minutes", "misses", "false_positives", "name_revisions")
#: Metrics summed over seeds in tables (the rest are averaged).
SUMMED = {"false_merges", "duplicates", "switches", "frames"}


def x_text(x) -> str:
    """A sweep value as a table cell and CSV field."""
    if x is None:
        return ""
    if isinstance(x, Mapping):
        return json.dumps(x, sort_keys=True)
    return str(x)


def write_csv(rows: Iterable[dict], path: str) -> None:
    """Every row, one per run and method."""
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "x": x_text(row.get("x"))})


def aggregate(rows: Sequence[dict], keys: Sequence[str]) -> list[dict]:
    """Rows grouped by ``keys`` (in first-seen order) with metrics over their seeds."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for row in rows:
        groups[tuple(x_text(row[k]) if k == "x" else row[k] for k in keys)].append(row)
    out = []
    for key, members in groups.items():
        item = dict(zip(keys, key))
        item["x_value"] = members[0].get("x")
        item["seeds"] = len(members)
        for metric, _ in METRICS + (("frames", ""),):
            values = [m[metric] for m in members
                      if not (isinstance(m[metric], float) and math.isnan(m[metric]))]
            if metric in SUMMED:
                item[metric] = sum(values)
            else:
                item[metric] = sum(values) / len(values) if values else math.nan
        exact = [m["count_exact_rate"] for m in members]
        item["count_exact_min"] = min(exact)
        out.append(item)
    return out


def _cell(metric: str, value) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "n/a"
    if metric in ("count_exact_rate", "count_exact_min"):
        return f"{100 * value:.1f} %"
    if metric in SUMMED:
        return str(int(value))
    if metric in ("rmse", "count_mae", "switches_per_person_min"):
        return f"{value:.3f}"
    return f"{value:.4f}"


def base_table(rows: Sequence[dict]) -> str:
    """Markdown: each base case and method, every metric (count exact as min / mean)."""
    items = aggregate([r for r in rows if r["group"] == "base"], ("case", "method"))
    head = ["scenario", "method", "count exact (min / mean)"] + [
        title for metric, title in METRICS if metric != "count_exact_rate"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 2 + "---:|" * (len(head) - 2)]
    for it in items:
        cells = [it["case"], it["method"],
                 f"{_cell('count_exact_min', it['count_exact_min'])} / "
                 f"{_cell('count_exact_rate', it['count_exact_rate'])}"]
        cells += [_cell(m, it[m]) for m, _ in METRICS if m != "count_exact_rate"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def sweep_table(rows: Sequence[dict], sweep_name: str, label: str,
                metrics: Sequence[str] = ("count_exact_rate", "moda")) -> str:
    """Markdown: one line per scenario and value, count exact and MODA of each method."""
    mine = [r for r in rows if r["group"] == sweep_name]
    methods = list(dict.fromkeys(r["method"] for r in mine))
    items = aggregate(mine, ("case", "x", "method"))
    by_key = {(it["case"], it["x"], it["method"]): it for it in items}
    titles = dict(METRICS)
    head = ["scenario", label] + [f"{titles[m]} {method}" for m in metrics for method in methods]
    lines = ["| " + " | ".join(head) + " |", "|---|---|" + "---:|" * (len(head) - 2)]
    for case, x in dict.fromkeys((it["case"], it["x"]) for it in items):
        cells = [case, x]
        cells += [_cell(m, by_key[(case, x, method)][m]) for m in metrics for method in methods]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown(suite: Suite, rows: Sequence[dict]) -> str:
    """The whole report: the base cases, then each sweep."""
    parts = [f"## Suite `{suite.name}`", "", suite.description.strip(), "",
             f"Seeds {list(suite.seeds)}, floor gate {suite.gate} m; count exact: min over "
             "seeds / mean; merges, duplicates and switches: sums over seeds; the rest: means.",
             "", "### Base cases", "", base_table(rows)]
    for sweep in suite.sweeps:
        parts += ["", f"### Sweep `{sweep.name}`: {sweep.label}", ""]
        if sweep.description:
            parts += [sweep.description.strip(), ""]
        parts.append(sweep_table(rows, sweep.name, sweep.label))
    return "\n".join(parts) + "\n"


def plot_sweeps(suite: Suite, rows: Sequence[dict], folder: str) -> list[str]:
    """One PNG per sweep: count exact and MODA against the value, a panel per scenario, a
    line per method. Returns the files written."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for sweep in suite.sweeps:
        mine = [r for r in rows if r["group"] == sweep.name]
        if not mine:
            continue
        numeric = all(isinstance(v, (int, float)) for v in sweep.values)
        positions = {x_text(v): (v if numeric else i) for i, v in enumerate(sweep.values)}
        items = aggregate(mine, ("case", "x", "method"))
        cases = list(sweep.cases)
        fig, axes = plt.subplots(2, len(cases), figsize=(3.2 * len(cases) + 0.8, 5.6),
                                 squeeze=False, sharex=True)
        for col, case in enumerate(cases):
            for row_index, (metric, title) in enumerate((("count_exact_rate", "count exact"),
                                                         ("moda", "MODA"))):
                ax = axes[row_index][col]
                for method in suite.methods:
                    pts = [(positions[it["x"]], it[metric]) for it in items
                           if it["case"] == case and it["method"] == method]
                    if pts:
                        ax.plot(*zip(*pts), marker="o", label=method)
                ax.set_ylim(min(0.0, ax.get_ylim()[0]), 1.02)
                ax.grid(alpha=0.3)
                if row_index == 0:
                    ax.set_title(case)
                if col == 0:
                    ax.set_ylabel(title)
                if row_index == 1:
                    ax.set_xlabel(sweep.label)
                    if not numeric:
                        ax.set_xticks(range(len(sweep.values)))
                        ax.set_xticklabels([x_text(v) for v in sweep.values], rotation=30,
                                           fontsize=7)
        axes[0][0].legend(fontsize=8)
        fig.suptitle(f"{suite.name}: {sweep.label}")
        fig.tight_layout()
        path = os.path.join(folder, f"{suite.name}_{sweep.name}.png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    return written
