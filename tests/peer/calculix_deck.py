r"""CalculiX peer of fingersim's frictional slide: the input deck writer and the .dat / .frd readers.

The deck reproduces a fingersim block case against a rigid cylinder (``[indenter] shape =
"cylinder"``, both axes in displacement control) in CalculiX (``ccx``, tested with 2.20):

* **Block**: fingersim's own mesh, node for node and element for element (CPE8, Abaqus node
  order in both codes; node and element ids are fingersim's 0-based indices + 1), z = 0, with the
  out-of-plane thickness on ``*SOLID SECTION`` (CalculiX expands each CPE8 into a one-layer C3D20
  of that thickness, the z displacements held by MPCs: plane strain). Bottom nodes fixed.
* **Material**: ``*HYPERELASTIC, NEO HOOKE`` with fingersim's C10 = mu/2 and D1 (the same
  energy ``C10 (I1b - 3) + (J - 1)^2 / D1`` in both codes).
* **Cylinder**: CalculiX has no analytic rigid surface. A ring sector of ``CPE8`` elements of
  the same thickness, one element through ``ring`` [m] below its outer radius R, its outer face
  (face S1 of every element, outward normal away from the centre) the master surface. The arc is
  cut into facets of angle ``facet / R``; the mid-side nodes lie on the circle, so the quadratic
  facet misses the circle by ~``facet^4 / (R^3 ...)`` (nothing at this size). Every node of the
  ring is driven by the same ``*BOUNDARY`` displacement: a rigid translation, exactly (its
  material never enters). RF of the indenter = the sum of the ring's nodal RF (``*NODE PRINT,
  TOTALS=ONLY``): the force of the drive on the indenter, fingersim's ``RF1``, ``RF2`` sign
  convention.
* **Contact**: ``*CONTACT PAIR, TYPE=SURFACE TO SURFACE`` (CalculiX' face-to-face penalty:
  integration points on the slave faces, the block's top, cut against the master faces), a
  linear pressure-overclosure law of slope ``penalty`` [Pa/m] (truly bilinear in face-to-face
  contact: zero pressure at any clearance), ``*FRICTION`` mu and a stick slope ``stick`` [Pa/m]
  (the tangential penalty: elastic slip tau / stick before slipping).
* **Steps**: ``*STEP, NLGEOM`` press (U2 of the ring ramped to the depth, U1 = 0), then slide
  (U1 ramped, U2 held), each of step time 1 (total times 0-1 and 1-2). ``*STATIC`` with
  automatic increments capped at 1 / n (n = ``press_increments``, ``slide_increments``; cut back
  by ccx if Newton struggles) and ``*TIME POINTS`` at k / n, so the outputs (``*NODE PRINT`` of
  the ring's summed RF, ``*NODE FILE`` U) fall on those times. (``DIRECT`` fixed increments
  collide with time points in ccx 2.20.)
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CCX = "ccx"
CPE8_FACES = ((0, 1, 4), (1, 2, 5), (2, 3, 6), (3, 0, 7))  # corners and mid-side of faces S1..S4 (0-based)


def ccx_path() -> str | None:
    """The ``ccx`` executable on PATH, or None."""
    return shutil.which(CCX)


@dataclass(frozen=True)
class Slide:
    """The loading and the contact set-up of the peer run (SI units)."""

    depth: float  # [m] the press, U2 = -depth at the end of step 1
    slide: float  # [m] U1 at the end of step 2
    mu: float  # [-]
    penalty: float  # [Pa/m] pressure per overclosure
    stick: float  # [Pa/m] shear traction per elastic slip
    press_increments: int  # fixed increments of step 1 (step time 1)
    slide_increments: int  # fixed increments of step 2 (step time 1)


def top_faces(elements: np.ndarray, nodes_in: np.ndarray) -> list[tuple[int, int]]:
    """(element index, face 1..4) of every CPE8 face whose three nodes are in ``nodes_in``."""
    inside = np.zeros(elements.max() + 1, dtype=bool)
    inside[nodes_in] = True
    out = []
    for e, conn in enumerate(elements):
        for f, (a, b, m) in enumerate(CPE8_FACES):
            if inside[conn[a]] and inside[conn[b]] and inside[conn[m]]:
                out.append((e, f + 1))
    return out


def ring_sector(centre, radius: float, ring: float, phi0: float, phi1: float, n: int):
    """Nodes (k, 2) and CPE8 elements (n, 8) (0-based) of the sector r in [R - ring, R] between
    the angles phi0 < phi1 [rad] measured from -y (phi = 0 the lowest point of the circle,
    x = xc + r sin phi, y = yc - r cos phi); the outer face (r = R) is face S1 of every element."""
    xc, yc = centre
    phi = np.linspace(phi0, phi1, 2 * n + 1)  # corner and mid-side angles
    radii = (radius, radius - ring / 2.0, radius - ring)

    def point(r, p):
        return (xc + r * math.sin(p), yc - r * math.cos(p))

    nodes, index = [], {}
    for j, r in enumerate(radii):
        for i, p in enumerate(phi):
            if j == 1 and i % 2 == 1:
                continue  # no centre node (serendipity)
            index[(j, i)] = len(nodes)
            nodes.append(point(r, p))
    elements = []
    for k in range(n):
        i0, im, i1 = 2 * k, 2 * k + 1, 2 * k + 2
        # counter-clockwise: along the outer arc (+phi: +x, up), then back along the inner arc
        elements.append([index[(0, i0)], index[(0, i1)], index[(2, i1)], index[(2, i0)],
                         index[(0, im)], index[(1, i1)], index[(2, im)], index[(1, i0)]])
    return np.array(nodes), np.array(elements, dtype=np.int64)


def _lines(values, per_line=8, fmt="{:d}"):
    vals = list(values)
    return [", ".join(fmt.format(v) for v in vals[i:i + per_line]) for i in range(0, len(vals), per_line)]


def write_deck(path: Path, mesh, thickness: float, C10: float, D1: float, centre, radius: float,
               load: Slide, ring: float, facet: float, span: tuple[float, float],
               controls: tuple[str, ...] = ()) -> dict:
    """Write the deck (module docstring) to ``path``; returns the ids used (for reading back).

    ``mesh``: fingersim's :class:`~fingersim.model.fe.mesh.Mesh` of the block (CPE8, node sets
    ``bottom``, ``top``); ``centre`` (2,) [m] the cylinder's centre at zero displacement;
    ``span`` (phi0, phi1) [rad] the angles of the ring's ends (from -y); ``controls``: extra
    model-definition lines (e.g. ``*CONTROLS``) written before the steps."""
    if mesh.kind != "CPE8":
        raise ValueError(f"the deck takes a CPE8 mesh, not {mesh.kind}")
    n_block = mesh.n_node
    n_arc = max(2, int(math.ceil(radius * (span[1] - span[0]) / facet)))
    rn, ring_el = ring_sector(centre, radius, ring, span[0], span[1], n_arc)
    ring_ids = n_block + 1 + np.arange(len(rn))
    e_block = mesh.n_elem
    L = ["** fingersim peer: block pressed and slid by a rigid cylinder (tests/peer/calculix_deck.py)",
         "*NODE, NSET=NALL"]
    L += [f"{i + 1}, {x:.15g}, {y:.15g}, 0" for i, (x, y) in enumerate(mesh.nodes)]
    L += [f"{n_block + 1 + i}, {x:.15g}, {y:.15g}, 0" for i, (x, y) in enumerate(rn)]
    L.append("*ELEMENT, TYPE=CPE8, ELSET=BLOCK")
    L += [f"{e + 1}, " + ", ".join(str(int(v) + 1) for v in conn) for e, conn in enumerate(mesh.elements)]
    L.append("*ELEMENT, TYPE=CPE8, ELSET=RING")
    L += [f"{e_block + 1 + k}, " + ", ".join(str(int(v) + n_block + 1) for v in conn) for k, conn in enumerate(ring_el)]
    L.append("*NSET, NSET=BOTTOM")
    L += _lines(np.asarray(mesh.node_sets["bottom"]) + 1)
    L.append("*NSET, NSET=RINGN")
    L += _lines(ring_ids)
    faces = top_faces(mesh.elements, mesh.node_sets["top"])
    L.append("*SURFACE, NAME=SKIN, TYPE=ELEMENT")
    L += [f"{e + 1}, S{f}" for e, f in faces]
    L.append("*SURFACE, NAME=CYL, TYPE=ELEMENT")
    L += [f"{e_block + 1 + k}, S1" for k in range(len(ring_el))]
    # RIGID: never enters (every ring node is driven); E = 1e4 x 6 C10, about 1e4 x the block's E.
    # The second LINEAR value (sigma_inf) is irrelevant to face-to-face contact but must be > 0.
    L += ["*MATERIAL, NAME=SKIN", "*HYPERELASTIC, NEO HOOKE", f"{C10:.15g}, {D1:.15g}",
          "*MATERIAL, NAME=RIGID", "*ELASTIC", f"{1e4 * 6 * C10:.6g}, 0.3",
          "*SOLID SECTION, ELSET=BLOCK, MATERIAL=SKIN", f"{thickness:.15g}",
          "*SOLID SECTION, ELSET=RING, MATERIAL=RIGID", f"{thickness:.15g}",
          "*SURFACE INTERACTION, NAME=FRIC",
          "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR", f"{load.penalty:.6g}, {1e-3 * C10:.6g}",
          "*FRICTION", f"{load.mu:.15g}, {load.stick:.6g}",
          "*CONTACT PAIR, INTERACTION=FRIC, TYPE=SURFACE TO SURFACE", "SKIN, CYL",
          "*BOUNDARY", "BOTTOM, 1, 2, 0."]
    L += list(controls)
    steps = ((load.press_increments, 0.0, -load.depth), (load.slide_increments, load.slide, -load.depth))
    for k, (n_inc, _, _) in enumerate(steps):  # step times of the outputs (model definition)
        L += [f"*TIME POINTS, NAME=T{k + 1}"] + _lines([(i + 1) / n_inc for i in range(n_inc)], fmt="{:.15g}")
    for k, (n_inc, u1, u2) in enumerate(steps):
        dt = 1.0 / n_inc
        tp = f"T{k + 1}"
        L += ["*STEP, NLGEOM, INC=10000", "*STATIC", f"{dt:.15g}, 1.0, {dt * 1e-3:.15g}, {dt:.15g}",
              "*BOUNDARY", f"RINGN, 1, 1, {u1:.15g}", f"RINGN, 2, 2, {u2:.15g}",
              f"*NODE PRINT, NSET=RINGN, TOTALS=ONLY, TIME POINTS={tp}", "RF",
              f"*NODE FILE, NSET=NALL, TIME POINTS={tp}", "U",
              "*END STEP"]
    path.write_text("\n".join(L) + "\n")
    return {"ring_nodes": ring_ids, "n_arc": n_arc, "n_slave_faces": len(faces)}


def run_ccx(deck: Path, timeout: float = 600.0, threads: int = 1) -> subprocess.CompletedProcess:
    """Run ``ccx`` on ``deck`` (``job.inp`` -> ``ccx -i job``) in its directory."""
    exe = ccx_path()
    if exe is None:
        raise FileNotFoundError("ccx is not on PATH")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), CCX_NPROC_STIFFNESS=str(threads),
               CCX_NPROC_EQUATION_SOLVER=str(threads))
    return subprocess.run([exe, "-i", deck.stem], cwd=deck.parent, capture_output=True, text=True,
                          timeout=timeout, env=env)


_TOTAL = re.compile(r"total force \(fx,fy,fz\) for set (\S+) and time\s+(\S+)")


def read_totals(dat: Path, nset: str = "RINGN") -> tuple[np.ndarray, np.ndarray]:
    """(t (k,), F (k, 3)) from the ``total force`` blocks of ``*NODE PRINT, TOTALS=ONLY`` in a
    .dat file: the total time and the summed RF (fx, fy, fz) of ``nset`` at each output."""
    times, forces = [], []
    lines = dat.read_text().splitlines()
    for i, line in enumerate(lines):
        m = _TOTAL.search(line)
        if m and m.group(1).upper() == nset.upper():
            j = i + 1
            while not lines[j].strip():
                j += 1
            times.append(float(m.group(2)))
            forces.append([float(v) for v in lines[j].split()[:3]])
    return np.array(times), np.array(forces).reshape(-1, 3)


def read_frd_displacements(frd: Path) -> list[tuple[float, dict[int, np.ndarray]]]:
    """The ``DISP`` blocks of an ASCII .frd file: [(time, {node id: (ux, uy, uz)})] in order."""
    out = []
    lines = frd.read_text().splitlines()
    i = 0
    t = math.nan
    while i < len(lines):
        line = lines[i]
        if line.startswith("  100C"):
            t = float(line[12:24])
            name = lines[i + 1][5:13].strip() if i + 1 < len(lines) else ""
            if name == "DISP":
                i += 2
                while i < len(lines) and lines[i].startswith(" -5"):
                    i += 1
                u = {}
                while i < len(lines) and lines[i].startswith(" -1"):
                    row = lines[i]
                    node = int(row[3:13])
                    vals = [float(row[13 + 12 * k:25 + 12 * k]) for k in range(3)]
                    u[node] = np.array(vals)
                    i += 1
                out.append((t, u))
                continue
        i += 1
    return out
