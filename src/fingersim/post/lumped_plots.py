"""Figures of a lumped run: e1..e5 x-positions (the seed's Fig. 2) and the contact forces/status."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fingersim.post.figures import pyplot as _plt, save_png as _save  # noqa: E402






def plot_positions(result, path: Path, ax=None) -> Path:
    """x-position time history of the contact nodes (seed Fig. 2)."""
    plt = _plt()
    m, tr = result.model, result.trajectory
    X = result.positions()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for node in m.contact_nodes:
        ax.plot(tr.t, 1e3 * X[:, node, 0], lw=1.2, label=m.node_names[node])
    s = result.summary
    ax.set_xlabel("time [s]")
    ax.set_ylabel("x position [mm]")
    ax.set_title(f"{result.case.name}: {s['regime']}  (r = F_T/(mu F_N) = {s['r']:.3g})", fontsize=10)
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
