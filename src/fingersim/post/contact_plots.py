r"""Figures of an FE run against a shaped indenter (matplotlib, Agg, atomic saves).

* :func:`plot_contact_map`: space-time maps of the contact state (CSTATUS: open / stick / slip)
  and of the shear traction CSHEAR, side by side, over the surface coordinate and time;
* :func:`plot_contact_profiles`: CPRESS and CSHEAR [kPa] along the surface at chosen times
  (default :func:`profile_rows`: the end of the press, Q/(mu P) = 0.25, 0.5, 0.75 on the loading
  branch, the end of the run);
* :func:`plot_stick_ratio`: the stick ratio against Q/(mu P) on the loading branch, with the 2D
  Cattaneo-Mindlin curve ``c/a = sqrt(1 - Q/(mu P))`` and the linear decrease ``1 - Q/(mu P)``
  measured on human fingertips (André et al. 2011).

The surface coordinate is the reference x [mm] when x is monotonic along the surface (a block,
a flat-topped mesh), else the reference arc length S [mm] (:func:`surface_coordinate`). The
maps and profiles show the part of the surface that is ever in contact, padded by a quarter
of its length on each side. Row k of a history is the state at the end of the increment
(t_{k-1}, t_k]; the maps draw it over that interval.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from fingersim.post.contact_metrics import LEVELS, OPEN, SLIP, STICK, gross_slip, in_contact, load_ratio, \
    loading_branch, stick_ratio_at
from fingersim.post.figures import pyplot as _plt, save_png as _save

mm = 1e3  # [mm/m]
kPa = 1e-3  # [kPa/Pa]
FIGURES = ("contact_map.png", "contact_profiles.png", "stick_ratio.png")
STATUS_COLOURS = {OPEN: (0.90, 0.90, 0.90), STICK: (0.122, 0.467, 0.706), SLIP: (0.839, 0.153, 0.157)}  # RGB
STATUS_NAMES = {OPEN: "open", STICK: "stick", SLIP: "slip"}
ANDRE_2011 = "André et al. 2011"


def figures(history, out: Path, *, mu: float, title: str | None = None) -> list[Path]:
    """The three contact figures (:data:`FIGURES`) of a history with a contact into ``out``."""
    out = Path(out)
    return [plot_contact_map(history, out / FIGURES[0], mu=mu, title=title),
            plot_contact_profiles(history, out / FIGURES[1], mu=mu, title=title),
            plot_stick_ratio(history, out / FIGURES[2], mu=mu, title=title)]


def _head(title: str | None, text: str) -> str:
    return ("" if title is None else f"{title}: ") + text


def surface_coordinate(contact, coordinate: str = "auto") -> tuple[np.ndarray, str]:
    """(the surface nodes' coordinate (m,) [m], its axis label): ``"x"`` the reference x, ``"S"``
    the reference arc length, ``"auto"`` x when it is strictly monotonic along the surface."""
    if coordinate == "auto":
        d = np.diff(contact.x)
        coordinate = "x" if len(d) and (np.all(d > 0) or np.all(d < 0)) else "S"
    if coordinate == "x":
        return contact.x, "x [mm]"
    if coordinate == "S":
        return contact.S, "arc length S along the surface [mm]"
    raise ValueError(f"coordinate {coordinate!r}: one of 'auto', 'x', 'S'")


def _window(history, coord: np.ndarray) -> tuple[float, float]:
    """[m] the coordinate range ever in contact, padded by a quarter of its length (at least two
    node spacings); the whole surface without contact."""
    status = history.contact.fields["CSTATUS"]
    ever = np.any(status != OPEN, axis=0)
    lo_all, hi_all = float(np.min(coord)), float(np.max(coord))
    if not ever.any():
        return lo_all, hi_all
    lo, hi = float(np.min(coord[ever])), float(np.max(coord[ever]))
    spacing = float(np.median(np.abs(np.diff(np.sort(coord))))) if len(coord) > 1 else 0.0
    pad = max(0.25 * (hi - lo), 2.0 * spacing)
    return max(lo_all, lo - pad), min(hi_all, hi + pad)


def _edges(v: np.ndarray) -> np.ndarray:
    """(n + 1,) cell edges around increasing centres v (n,): midpoints, the ends mirrored."""
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _marks(ax, history, mu: float, *, horizontal: bool) -> None:
    """The start of the tangential loading and the gross slip onset as lines (time on y if
    ``horizontal``, else on x)."""
    line = ax.axhline if horizontal else ax.axvline
    br = loading_branch(history, mu) if mu > 0 else None
    if br is not None and br[0] > 0:
        line(history.t[br[0]], color="k", lw=0.8, ls="--", label="tangential loading starts")
    g = gross_slip(history, mu)
    if g is not None:
        line(g.t_onset, color="k", lw=0.8, ls=":", label="gross slip")


# ---------------------------------------------------------------------------------------------
# the space-time map
# ---------------------------------------------------------------------------------------------

def plot_contact_map(history, path: Path, *, mu: float = 0.0, coordinate: str = "auto",
                     title: str | None = None) -> Path:
    """CSTATUS (categorical: open, stick, slip) and CSHEAR [kPa] (diverging, symmetric about 0)
    over the surface coordinate [mm] and time [s], side by side; the start of the tangential
    loading and the gross slip onset marked."""
    plt = _plt()
    c = history.contact
    coord, xlabel = surface_coordinate(c, coordinate)
    lo, hi = _window(history, coord)
    order = np.argsort(coord, kind="stable")
    x = coord[order]
    keep = (x >= lo) & (x <= hi)
    x = x[keep]
    cols = order[keep]
    t = history.t
    # row k over (t_{k-1}, t_k]: drop the t = 0 row when there are later ones
    rows = np.arange(1, len(t)) if len(t) > 1 else np.arange(len(t))
    t_edges = np.concatenate([[t[0]], t[1:]]) if len(t) > 1 else np.array([t[0] - 0.5, t[0] + 0.5])
    x_edges = mm * _edges(x)
    status = c.fields["CSTATUS"][np.ix_(rows, cols)]
    rgb = np.zeros(status.shape + (3,))
    for code, colour in STATUS_COLOURS.items():
        rgb[status == code] = colour
    shear = kPa * c.fields["CSHEAR"][np.ix_(rows, cols)]
    vmax = float(np.max(np.abs(shear))) if shear.size else 0.0
    vmax = vmax if vmax > 0 else 1.0
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11.0, 4.6), sharey=True)
    a1.pcolormesh(x_edges, t_edges, rgb, shading="flat")
    for code in (OPEN, STICK, SLIP):
        a1.plot([], [], "s", ms=8, color=STATUS_COLOURS[code], label=STATUS_NAMES[code])
    im = a2.pcolormesh(x_edges, t_edges, shear, shading="flat", cmap="RdBu_r", vmin=-vmax, vmax=vmax)
    cb = fig.colorbar(im, ax=a2)
    cb.set_label("CSHEAR [kPa]")
    for ax in (a1, a2):
        _marks(ax, history, mu, horizontal=True)
        ax.set_xlabel(xlabel)
        ax.set_xlim(x_edges[0], x_edges[-1])
        ax.set_ylim(t_edges[0], t_edges[-1])
    a1.set_ylabel("time [s]")
    a1.set_title("contact state CSTATUS", fontsize=9)
    a2.set_title("shear traction CSHEAR on the skin (positive towards +x)", fontsize=9)
    a1.legend(fontsize=7, loc="upper left", framealpha=0.85)
    fig.suptitle(_head(title, "contact state and shear over the surface and time"), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# ---------------------------------------------------------------------------------------------
# profiles
# ---------------------------------------------------------------------------------------------

def profile_rows(history, mu: float, levels: Sequence[float] = LEVELS) -> list[int]:
    """Default rows of the profiles: the end of the press (the start of the tangential loading
    branch; without one, the first row of the largest normal force), the rows nearest to
    ``Q/(mu P)`` = each level on the loading branch (where reached), and the last row."""
    n = history.n
    rows: list[int] = []
    on = in_contact(history)
    if on.any():
        br = loading_branch(history, mu) if mu > 0 else None
        if br is not None:
            rows.append(br[0])
            for a in stick_ratio_at(history, mu, levels):
                if a.t is not None:
                    rows.append(int(np.argmin(np.abs(history.t - a.t))))
        else:
            P = history.contact.scalars["normal_force"]
            rows.append(int(np.argmax(P)))
    rows.append(n - 1)
    return sorted(set(rows))


def plot_contact_profiles(history, path: Path, *, mu: float = 0.0, times: Sequence[float] | None = None,
                          coordinate: str = "auto", title: str | None = None) -> Path:
    """CPRESS [kPa] (top) and CSHEAR [kPa] (bottom) along the surface at the rows nearest to
    ``times`` [s] (default :func:`profile_rows`), each labelled with its time and Q/(mu P); slip
    nodes marked with open circles, and +-mu CPRESS of the last profile (the Coulomb bound) in grey."""
    plt = _plt()
    c = history.contact
    t = history.t
    if times is None:
        rows = profile_rows(history, mu)
    else:
        rows = sorted({int(np.argmin(np.abs(t - float(s)))) for s in times})
    coord, xlabel = surface_coordinate(c, coordinate)
    lo, hi = _window(history, coord)
    order = np.argsort(coord, kind="stable")
    x = coord[order]
    keep = (x >= lo) & (x <= hi)
    x, cols = x[keep], order[keep]
    q = load_ratio(history, mu) if mu > 0 else load_ratio(history)
    qname = "Q/(μP)" if mu > 0 else "Q/P"
    cmap = plt.get_cmap("viridis")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.0, 6.4), sharex=True)
    for i, k in enumerate(rows):
        colour = cmap(i / max(len(rows) - 1, 1) * 0.9)
        qk = q[k]
        label = f"t = {t[k]:.3g} s, {qname} = " + (f"{qk:.2f}" if np.isfinite(qk) else "-")
        p = kPa * c.fields["CPRESS"][k, cols]
        s = kPa * c.fields["CSHEAR"][k, cols]
        slip = c.fields["CSTATUS"][k, cols] == SLIP
        a1.plot(mm * x, p, "-o", ms=2.5, lw=1.3, color=colour, label=label)
        a2.plot(mm * x, s, "-o", ms=2.5, lw=1.3, color=colour)
        if slip.any():
            a2.plot(mm * x[slip], s[slip], "o", ms=6, mfc="none", mec=colour, lw=0)
    if mu > 0 and rows:
        k = rows[-1]
        bound = mu * kPa * c.fields["CPRESS"][k, cols]
        a2.plot(mm * x, bound, color="0.6", lw=0.9, ls="--", label=f"± μ CPRESS at t = {t[k]:.3g} s (μ = {mu:g})")
        a2.plot(mm * x, -bound, color="0.6", lw=0.9, ls="--")
    a2.plot([], [], "o", ms=6, mfc="none", mec="0.3", lw=0, label="slipping node")
    a1.set_ylabel("CPRESS [kPa]")
    a2.set_ylabel("CSHEAR [kPa]")
    a2.axhline(0.0, color="0.5", lw=0.6)
    a2.set_xlabel(xlabel)
    a1.legend(fontsize=7)
    a2.legend(fontsize=7)
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    a1.set_title("contact pressure", fontsize=9)
    a2.set_title("shear traction on the skin (positive towards +x)", fontsize=9)
    fig.suptitle(_head(title, "contact pressure and shear profiles"), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# ---------------------------------------------------------------------------------------------
# the stick ratio
# ---------------------------------------------------------------------------------------------

def cattaneo_mindlin(q: np.ndarray) -> np.ndarray:
    """[-] the stick ratio c/a = sqrt(1 - q) of a 2D (cylinder) Cattaneo-Mindlin contact at
    q = Q/(mu P) in [0, 1] (0 beyond)."""
    q = np.asarray(q, dtype=float)
    return np.sqrt(np.clip(1.0 - q, 0.0, None))


def plot_stick_ratio(history, path: Path, *, mu: float, title: str | None = None) -> Path:
    """The stick ratio (stuck / contact width) [-] against Q/(mu P) [-] on the loading branch
    (:func:`~fingersim.post.contact_metrics.loading_branch`), the other rows in contact faint,
    the readings at 0.25, 0.5, 0.75 marked, with the 2D Cattaneo-Mindlin curve
    ``sqrt(1 - Q/(mu P))`` and the linear decrease ``1 - Q/(mu P)`` measured on human
    fingertips (André et al. 2011)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    qq = np.linspace(0.0, 1.0, 201)
    ax.plot(qq, cattaneo_mindlin(qq), color="0.25", lw=1.2, label="Cattaneo-Mindlin (2D): √(1 − Q/(μP))")
    ax.plot(qq, 1.0 - qq, color="tab:orange", lw=1.2, ls="--",
            label=f"1 − Q/(μP): linear decrease measured on human fingertips ({ANDRE_2011})")
    note = None
    br = loading_branch(history, mu) if mu > 0 else None
    if br is not None:
        q = load_ratio(history, mu)
        sr = history.contact.scalars["stick_ratio"]
        on = in_contact(history)
        k0, k1 = br
        other = on.copy()
        other[k0: k1 + 1] = False
        if other.any():
            ax.plot(q[other], sr[other], ".", color="0.7", ms=4, label="other rows in contact")
        sel = np.arange(k0, k1 + 1)
        sel = sel[on[sel]]
        ax.plot(q[sel], sr[sel], "-o", color="tab:blue", ms=3.5, lw=1.4, label="FE, loading branch")
        read = [a for a in stick_ratio_at(history, mu) if a.stick_ratio is not None]
        if read:
            ax.plot([a.level for a in read], [a.stick_ratio for a in read], "D", color="tab:red", ms=6,
                    mfc="none", label="read at Q/(μP) = " + ", ".join(f"{a.level:g}" for a in read))
    else:
        note = "no loading branch: μ = 0" if not mu > 0 else "no contact"
    if note:
        ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", fontsize=9, color="0.3")
    ax.set_xlim(0.0, 1.05)
    ax.set_ylim(-0.03, 1.05)
    ax.set_xlabel("tangential load ratio Q/(μP) [-]")
    ax.set_ylabel("stick ratio: stuck / contact width [-]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(_head(title, f"stick ratio through the tangential loading (μ = {mu:g})"), fontsize=10)
    return _save(fig, path)


# ---------------------------------------------------------------------------------------------
# the slide study
# ---------------------------------------------------------------------------------------------

def plot_study_stick_ratio(branches, path: Path) -> Path:
    """The stick ratio [-] against Q/(mu P) [-] on the loading branch of every drag run of the
    slide study (``branches``: (row, history) pairs, the row with ``material``, ``load_gf``
    [gf] and ``mu``), one panel per coefficient, a colour per skin and a line style per load,
    with the 2D Cattaneo-Mindlin curve and the linear decrease measured on human fingertips."""
    plt = _plt()
    mus = sorted({float(r["mu"]) for r, _ in branches}, reverse=True)
    skins = sorted({str(r["material"]) for r, _ in branches})
    loads = sorted({round(float(r["load_gf"])) for r, _ in branches})
    colours = {s: f"C{i}" for i, s in enumerate(skins)}
    styles = {g: ls for g, ls in zip(loads, ("-", "--", ":", "-."))}
    fig, axes = plt.subplots(1, len(mus), figsize=(6.0 * len(mus), 4.8), squeeze=False)
    qq = np.linspace(0.0, 1.0, 201)
    for ax, mu in zip(axes[0], mus):
        ax.plot(qq, cattaneo_mindlin(qq), color="0.2", lw=2.0, alpha=0.6, label="Cattaneo-Mindlin (2D): √(1 − Q/(μP))")
        ax.plot(qq, 1.0 - qq, color="0.2", lw=1.2, ls=(0, (1, 2)),
                label=f"1 − Q/(μP): human fingertips ({ANDRE_2011})")
        for row, h in branches:
            if float(row["mu"]) != mu or h.contact is None:
                continue
            br = loading_branch(h, mu)
            if br is None:
                continue
            q = load_ratio(h, mu)
            sr = h.contact.scalars["stick_ratio"]
            sel = np.arange(br[0], br[1] + 1)
            sel = sel[in_contact(h)[sel]]
            ax.plot(q[sel], sr[sel], ls=styles[round(float(row["load_gf"]))], color=colours[str(row["material"])],
                    lw=1.3, label=f"{row['material']}, {float(row['load_gf']):.0f} gf")
        ax.set_xlim(0.0, 1.05)
        ax.set_ylim(-0.03, 1.05)
        ax.set_xlabel("tangential load ratio Q/(μP) [-]")
        ax.set_ylabel("stick ratio: stuck / contact width [-]")
        ax.set_title(f"μ = {mu:g}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="lower left")
    fig.suptitle("the FE fingertip dragged over a flat: stick ratio through the tangential loading", fontsize=10)
    return _save(fig, path)


def plot_study_textures(textures, path: Path) -> Path:
    """RF1 [N] and S22 [kPa] at every sensor against the indenter's U1 [mm] for each texture
    slide of the slide study (``textures``: dicts with ``case`` and ``history``)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(7.2, 6.4), sharex=True)
    for i, t in enumerate(textures):
        h = t["history"]
        c = h.contact.scalars
        moving = c["U1"] > 0.0
        axes[0].plot(c["U1"][moving] * mm, c["RF1"][moving], color=f"C{i}", lw=1.2, label=t["case"])
        for j, (name, q) in enumerate(h.sensors.items()):
            axes[1].plot(c["U1"][moving] * mm, q["S22"][moving] * kPa, color=f"C{i}", ls=("-", "--", ":")[j % 3],
                         lw=1.1, label=f"{t['case']}: S22 at {name}")
    axes[0].set_ylabel("RF1, tangential force [N]")
    axes[1].set_ylabel("S22 under the skin [kPa]")
    axes[1].set_xlabel("indenter U1, slide distance [mm]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("the FE fingertip slid over braille dots and a grating", fontsize=10)
    return _save(fig, path)
