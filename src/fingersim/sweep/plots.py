"""The usual views of a sweep's results table (``fingersim sweep --plot``).

* ``<metric>_vs_<x>.png``: the metric against one varied input; with a second input, one series
  per value of it (or the points coloured by it, for sampled designs).
* ``<metric>_over_<x>_<y>.png``: a heat map of the metric over two inputs: cells when the points
  form a grid over them, coloured markers otherwise.

The metric is any column of the table, by its full name (``final_velocity [m/s]``) or without its
unit (``final_velocity``). A text metric (the lumped ``regime``) is drawn by category, with the
regime map's colours. Failed runs are drawn as grey crosses. Inputs that are names (a material)
are placed at equal spacing, labelled.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Sequence

import numpy as np

from fingersim.errors import CaseError
from fingersim.post.figures import pyplot, save_png
from fingersim.post.lumped_plots import REGIME_COLORS

DEFAULT_METRIC = {"lumped": "regime", "fe": "sensors.surface.max_abs_LE22 [-]"}
FAILED = "#999999"


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text.split(" [")[0]).strip("_")


def find_column(columns: Sequence[str], name: str, what: str, allowed: Sequence[str] | None = None) -> str:
    """The column ``name`` names: the full column or its name without the unit."""
    if name in columns:
        return name
    hits = [c for c in columns if c.split(" [")[0] == name]
    if len(hits) == 1:
        return hits[0]
    choices = [c.split(" [")[0] for c in (allowed if allowed is not None else columns)]
    shown = ", ".join(choices[:25]) + (", ..." if len(choices) > 25 else "")
    raise CaseError(what, name, f"not a column of the results table; allowed: {shown}")


def metric_columns(table) -> list[str]:
    """The columns that can be drawn as a metric: numbers and text, not bookkeeping."""
    skip = {"run [-]", "status", "error", "case", "worker", "case_hash", "run_dir", "reused", "warnings"}
    return [c for c in table.columns if c not in skip]


def sweep_figures(table, plan, out: Path, metric: str | None = None, x: str | None = None,
                  y: str | None = None) -> list[Path]:
    """Write the views of ``table`` (a sweep's results) into ``out``; return the paths."""
    inputs = [f.column for f in plan.fields]
    if not len(table):
        return []
    metric = metric or plan.plot.metric or DEFAULT_METRIC.get(plan.engine, "")
    m_col = find_column(list(table.columns), metric, "--metric", metric_columns(table))
    x_col = find_column(inputs, x or plan.plot.x or plan.fields[0].text, "plot.x") if inputs else None
    rest = [c for c in inputs if c != x_col]
    y_col = find_column(inputs, y or plan.plot.y, "plot.y") if (y or plan.plot.y) else (rest[0] if rest else None)
    if y_col == x_col:
        raise CaseError("plot.y", y_col, "a varied input other than plot.x")
    out = Path(out)
    paths = [_line(table, m_col, x_col, y_col, out / f"{_slug(m_col)}_vs_{_slug(x_col)}.png", plan.name)]
    if y_col is not None:
        paths.append(_heat(table, m_col, x_col, y_col, out / f"{_slug(m_col)}_over_{_slug(x_col)}_{_slug(y_col)}.png",
                           plan.name))
    return paths


def _axis(values) -> tuple[np.ndarray, list[str] | None]:
    """Numeric positions of an input column; names get 0, 1, 2, ... and tick labels."""
    vals = list(values)
    if all(isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in vals):
        return np.asarray(vals, dtype=float), None
    labels = sorted({str(v) for v in vals})
    return np.array([labels.index(str(v)) for v in vals], dtype=float), labels


def _categories(values) -> tuple[list[str], dict[str, str]]:
    cats = [c for c in REGIME_COLORS if c in set(values)] + sorted(set(values) - set(REGIME_COLORS))
    cmap = pyplot().get_cmap("tab10")
    colors = {c: REGIME_COLORS.get(c, cmap(i % 10)) for i, c in enumerate(cats)}
    return cats, colors


def _is_text(series) -> bool:
    return any(isinstance(v, str) for v in series if v is not None)


def _line(table, m_col, x_col, y_col, path: Path, title: str) -> Path:
    plt = pyplot()
    ok = table[table["status"] == "ok"]
    bad = table[table["status"] != "ok"]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    xs, xlabels = _axis(table[x_col])
    pos = dict(zip(table.index, xs))
    text_metric = _is_text(ok[m_col])
    if text_metric:
        cats, colors = _categories([v for v in ok[m_col] if v is not None])
        ys = [cats.index(v) for v in ok[m_col]]
        ax.scatter([pos[i] for i in ok.index], ys, c=[colors[v] for v in ok[m_col]], s=40, marker="s")
        ax.set_yticks(range(len(cats)), [c.replace("_", " ") for c in cats])
    elif y_col is not None and ok[y_col].nunique() <= 8:
        for v, grp in ok.groupby(y_col, sort=True):
            order = np.argsort([pos[i] for i in grp.index])
            xg = np.array([pos[i] for i in grp.index])[order]
            ax.plot(xg, grp[m_col].to_numpy(dtype=float)[order], "o-", ms=4, lw=1.2,
                    label=f"{y_col} = {v:.4g}" if isinstance(v, float) else f"{y_col} = {v}")
        ax.legend(fontsize=7)
    else:
        kw = {}
        if y_col is not None and not _is_text(ok[y_col]):
            kw = {"c": ok[y_col].to_numpy(dtype=float), "cmap": "viridis"}
        sc = ax.scatter([pos[i] for i in ok.index], ok[m_col].to_numpy(dtype=float), s=22, **kw)
        if kw:
            fig.colorbar(sc, ax=ax, label=y_col)
    if len(bad):
        ymin = 0 if text_metric else np.nanmin(ok[m_col].to_numpy(dtype=float)) if len(ok) else 0.0
        ax.scatter([pos[i] for i in bad.index], [ymin] * len(bad), marker="x", c=FAILED, label="failed")
    if xlabels:
        ax.set_xticks(range(len(xlabels)), xlabels)
    ax.set_xlabel(x_col)
    ax.set_ylabel(m_col)
    ax.set_title(f"{title}: {m_col.split(' [')[0]} against {x_col.split(' [')[0]}", fontsize=10)
    ax.grid(alpha=0.3)
    return save_png(fig, path)


def _heat(table, m_col, x_col, y_col, path: Path, title: str) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.6))
    xs, xlabels = _axis(table[x_col])
    ys, ylabels = _axis(table[y_col])
    ok = (table["status"] == "ok").to_numpy()
    vals = table[m_col].tolist()
    text_metric = _is_text([v for v, good in zip(vals, ok) if good])
    ux, uy = np.unique(xs), np.unique(ys)
    pairs = set(zip(xs.tolist(), ys.tolist()))
    is_grid = len(pairs) == len(ux) * len(uy) == len(table) and len(ux) > 1 and len(uy) > 1
    if text_metric:
        cats, colors = _categories([v for v, good in zip(vals, ok) if good])
        code = np.array([cats.index(v) if good else np.nan for v, good in zip(vals, ok)], dtype=float)
    else:
        code = np.array([float(v) if good and v is not None else np.nan for v, good in zip(vals, ok)])
    if is_grid:
        grid = np.full((len(uy), len(ux)), np.nan)
        for xv, yv, c in zip(xs, ys, code):
            grid[np.searchsorted(uy, yv), np.searchsorted(ux, xv)] = c
        if text_metric:
            from matplotlib.colors import BoundaryNorm, ListedColormap  # lazy: matplotlib, after pyplot()

            cmap = ListedColormap([colors[c] for c in cats])
            norm = BoundaryNorm(np.arange(len(cats) + 1) - 0.5, len(cats))
            ax.pcolormesh(_edges(ux), _edges(uy), grid, cmap=cmap, norm=norm, shading="flat")
        else:
            im = ax.pcolormesh(_edges(ux), _edges(uy), grid, cmap="viridis", shading="flat")
            fig.colorbar(im, ax=ax, label=m_col)
    else:
        good = ~np.isnan(code)
        if text_metric:
            ax.scatter(xs[good], ys[good], c=[colors[cats[int(c)]] for c in code[good]], s=50, marker="s")
        else:
            sc = ax.scatter(xs[good], ys[good], c=code[good], cmap="viridis", s=50)
            fig.colorbar(sc, ax=ax, label=m_col)
    if text_metric:
        from matplotlib.patches import Patch  # lazy: matplotlib (0.3 s), as pyplot() (post.figures)

        ax.legend(handles=[Patch(color=colors[c], label=c.replace("_", " ")) for c in cats], fontsize=7,
                  loc="best")
    failed = ~ok
    if failed.any():
        ax.scatter(xs[failed], ys[failed], marker="x", c=FAILED, s=40, label="failed")
    if xlabels:
        ax.set_xticks(range(len(xlabels)), xlabels)
    if ylabels:
        ax.set_yticks(range(len(ylabels)), ylabels)
    ax.set_xlabel(x_col)
    ax.set_ylabel(y_col)
    ax.set_title(f"{title}: {m_col.split(' [')[0]}", fontsize=10)
    return save_png(fig, path)


def _edges(centers: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (half-way between neighbours)."""
    c = np.asarray(centers, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])
