"""A run's metrics as the console shows them after ``zoo fit`` and ``zoo eval``."""

from __future__ import annotations

#: a table with more metrics than this prints one metric a line, the rows across
WIDE_TABLE = 10


def format_metrics(result: dict) -> str:
    """A run's metrics: a table per split for ``split/row/metric`` keys (the paper's Table III),
    else aligned ``key value`` lines; columns are marked ↑ or ↓ by the run's
    ``higher_is_better``. A table of more than :data:`WIDE_TABLE` metrics (the Vision2Touch paper's
    per
    property) is printed with the metrics down and the rows across."""
    higher_is_better = result.get("higher_is_better") or {}
    metrics = result.get("metrics", {})
    lines = [f"{result.get('recipe')} ({result.get('stage')}, {result.get('hash')})"]
    tables: dict[str, dict[str, dict[str, float | None]]] = {}
    flat = {}
    for key, value in metrics.items():
        parts = key.split("/")
        if len(parts) == 3:
            tables.setdefault(parts[0], {}).setdefault(parts[1], {})[parts[2]] = value
        else:
            flat[key] = value
    width = max((len(k) for k in flat), default=10)
    lines += [f"  {k:<{width}}  {_number(v)}" for k, v in sorted(flat.items())]
    arrows = {True: " ↑", False: " ↓", None: ""}  # None: a measure, neither way better
    for split, rows in tables.items():
        columns = list(dict.fromkeys(m for row in rows.values() for m in row))
        head = [f"{c}{arrows[higher_is_better.get(c, True)]}" for c in columns]
        lines.append(f"\n{split}:")
        if len(columns) > WIDE_TABLE:  # many metrics (per property): they run down the page
            width = max(len(h) for h in head)
            lines.append("  " + " " * width + "".join(f"{r:>12}" for r in rows))
            for c, h in zip(columns, head, strict=True):
                cells = "".join(f"{_number(values.get(c)):>12}" for values in rows.values())
                lines.append(f"  {h:<{width}}{cells}")
            continue
        name_width = max(len(r) for r in rows)
        cell = max(12, 1 + max(len(h) for h in head))  # a space between long headers
        lines.append("  " + " " * name_width + "".join(f"{h:>{cell}}" for h in head))
        for row, values in rows.items():
            lines.append(
                f"  {row:<{name_width}}"
                + "".join(f"{_number(values.get(c)):>{cell}}" for c in columns)
            )
    times = result.get("wall_time_s", {})
    if times:
        lines.append("  wall time: " + ", ".join(f"{k} {v:.0f} s" for k, v in times.items()))
    return "\n".join(lines)


def _number(value: float | None) -> str:
    if value is None or value != value:
        return "n/a"
    return f"{value:.4f}" if abs(value) >= 1e-3 or value == 0 else f"{value:.2e}"
