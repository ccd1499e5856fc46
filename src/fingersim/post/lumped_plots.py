"""Figures of a lumped run: e1..e5 x-positions (as in Fig. 2 of the lumped-finger paper, "Analysis
method for finger-machine non-smooth contact considering flexibility of skin") and the contact
forces/status."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fingersim.post.figures import pyplot as _plt, save_png as _save

FIGURES = ("positions.png", "contacts.png")


def figures(result, out: Path) -> list[Path]:
    """The figures of a lumped run (:class:`~fingersim.results.lumped.LumpedResult`) into ``out``."""
    return [plot_positions(result, Path(out) / FIGURES[0]), plot_contacts(result, Path(out) / FIGURES[1])]


REGIME_COLORS = {
    "no_slip": "#4c72b0",
    "stick_slip_then_stop": "#55a868",
    "steady_sliding": "#8172b2",
    "accelerating": "#c44e52",
    "failed": "#999999",
}


def plot_positions(result, path: Path, ax=None) -> Path:
    """x-position time history of the contact nodes (the lumped-finger paper's Fig. 2)."""
    plt = _plt()
    m, tr = result.model, result.trajectory
    X = result.positions()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for node in m.contact_nodes:
        ax.plot(tr.t, 1e3 * X[:, node, 0], lw=1.2, label=m.node_names[node])
    s = result.summary
    ax.set_xlabel("time [s]")
    ax.set_ylabel("x position [mm]")
    what = s["regime"] if s.get("regime") else s.get("status", "")
    ax.set_title(f"{result.case.name}: {what}  (r = F_T/(mu F_N) = {s['r']:.3g})", fontsize=10)
    ax.legend(ncol=5, fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_contacts(result, path: Path) -> Path:
    """Contact forces (normal, tangential) and stick/slip/open status over time."""
    plt = _plt()
    m, tr = result.model, result.trajectory
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(6.4, 6.4), sharex=True,
                                     gridspec_kw={"height_ratios": [2, 2, 1.3]})
    for c, node in enumerate(m.contact_nodes):
        name = m.node_names[node]
        a1.plot(tr.t, tr.p[:, 2 * c] / tr.dt, lw=1, label=name)
        a2.plot(tr.t, tr.p[:, 2 * c + 1] / tr.dt, lw=1, label=name)
    a1.set_ylabel("normal force fN [N]")
    a2.set_ylabel("tangential force fT [N]")
    a1.legend(ncol=5, fontsize=8)
    cmap = plt.matplotlib.colors.ListedColormap(["#dddddd", "#3b7dd8", "#d8553b"])
    a3.imshow(tr.cstatus.T, aspect="auto", interpolation="nearest", cmap=cmap, vmin=0, vmax=2,
              extent=(tr.t[0], tr.t[-1], len(m.contact_nodes) - 0.5, -0.5))
    a3.set_yticks(np.arange(len(m.contact_nodes)), [m.node_names[n] for n in m.contact_nodes])
    a3.set_ylabel("status")
    a3.set_xlabel("time [s]")
    a3.set_title("grey open, blue stick, red slip", fontsize=8)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    return _save(fig, path)


def plot_map(points, mu: float, path: Path, title: str = "", yaxis: str = "F_T") -> Path:
    """Regimes over (F_N, F_T) [N], or over (F_N, r) with ``yaxis = "r"``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    y_of = (lambda p: p.r) if yaxis == "r" else (lambda p: p.F_T)
    for regime, color in REGIME_COLORS.items():
        sel = [p for p in points if p.regime == regime]
        if sel:
            ax.scatter([p.F_N for p in sel], [y_of(p) for p in sel], c=color, s=46, marker="s",
                       label=regime.replace("_", " "), edgecolors="none")
    fn = np.array([p.F_N for p in points])
    x = np.linspace(0, fn.max() * 1.05, 50)
    if yaxis == "r":
        ax.axhline(1.0, color="k", ls="--", lw=1, label="r = 1")
        ax.set_ylabel("r = F_T / (mu F_N) [-]")
    else:
        ax.plot(x, mu * x, "k--", lw=1, label="r = 1: F_T = mu F_N")
        ax.set_ylabel("F_T [N]")
    ax.set_xlabel("F_N [N]")
    ax.set_xlim(0, None)
    ax.set_ylim(0, None)
    ax.set_title(title or "regime map", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_overview(results: dict, path: Path) -> Path:
    """Four panels: x(t) of e1..e5 for the paper's literal Table 1 loads, the 4.6 N reading and the
    spring drive (in the style of the lumped-finger paper's Fig. 2)."""
    plt = _plt()
    names = ["slide_340gf", "slide_280gf", "slide_reading_4p6N_340gf", "slide_spring_drive_280gf"]
    titles = ["paper's Table 1: 340 gf, F_T = 6.9 N", "paper's Table 1: 280 gf, F_T = 6.9 N",
              "reading: 340 gf, F_T = 4.6 N", "280 gf, spring drive 20 mm/s"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4))
    for ax, name, title in zip(axes.flat, names, titles):
        res = results.get(name)
        if res is None:
            ax.set_visible(False)
            continue
        m, tr = res.model, res.trajectory
        X = res.positions()
        for node in m.contact_nodes:
            ax.plot(tr.t, 1e3 * (X[:, node, 0] - X[0, node, 0]), lw=1.1, label=m.node_names[node])
        s = res.summary
        ratio = "" if "spring" in name else f" (r = {s['r']:.2f})"
        ax.set_title(f"{title}\n-> {(s['regime'] or s['status']).replace('_', ' ')}{ratio}", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("x displacement [mm]")
        if name in ("slide_340gf", "slide_280gf"):  # metres of sliding: log scale
            ax.set_yscale("symlog", linthresh=1.0)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(ncol=5, fontsize=7)
    fig.tight_layout()
    return _save(fig, path, dpi=120)
