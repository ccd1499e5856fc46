"""Mesh files in and out (meshio), mesh checks, and sensor points.

Reading (:func:`read_mesh`): any format meshio reads; gmsh ``.msh`` (2.2 and 4.1) is the
reference. The 2D cells must all be ``quad8`` (-> ``CPE8``) or all ``triangle6`` (-> ``CPE6``).
meshio's node order for both (corners counter-clockwise, then the mid-side nodes of edges 1-2,
2-3, 3-4 (3-1)) is gmsh's and Abaqus', so no renumbering is needed (checked by the round-trip
tests). Named regions become sets:

* 2D named regions (gmsh physical surfaces, Abaqus ``*ELSET``) -> element sets;
* 1D and 0D named regions (physical curves / points) -> node sets of the nodes of their cells,
  and point sets (Abaqus ``*NSET``) -> node sets;
* a 0D region named ``sensor:NAME`` holding one node -> the sensor ``NAME``.

Abaqus decks: meshio 5.3 does not know the plane elements; ``CPE8``/``CPS8`` (and ``R``/``H``
variants) are mapped to ``quad8`` and ``CPE6``/``CPS6`` to ``triangle6`` in meshio's Abaqus table
(added entries only) before reading an ``.inp``. meshio's own messages go to the log, and a file
it cannot read is a :class:`CaseError`, not meshio's ``sys.exit``.

Sets are sorted node / element indices. Coordinates are multiplied by ``scale`` (e.g. ``1e-3``
for a file in millimetres) to give metres.

Writing (:func:`write_msh`): gmsh MSH 2.2 (ASCII by default), which gmsh and meshio read. Element
sets -> physical surfaces (an element in several sets is repeated, once per set, which is how
gmsh itself writes MSH 2.2; :func:`read_mesh` merges repeated elements);
node sets -> physical curves of ``line3`` boundary faces when the set is exactly a set of
element faces, else physical points of ``vertex`` cells; sensors -> physical points
``sensor:NAME``. Reading a written file back gives the same mesh (nodes, elements, sets,
sensors; not ``info``).

Checks (:func:`check_mesh`, run by :func:`read_mesh`): every node used by an element, no two
nodes at the same place, every element counter-clockwise with ``det J > 0`` at all Gauss points;
:func:`read_mesh` also refuses two elements on the same nodes (an exact repeat is merged).
"""
from __future__ import annotations

import io
import logging
import math
from collections.abc import Iterable, Mapping
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import replace
from pathlib import Path

import numpy as np

from fingersim.errors import CaseError
from fingersim.model.fe.geometry import boundary_faces, jacobian_determinants, orient_counterclockwise
from fingersim.model.fe.mesh import Mesh

log = logging.getLogger(__name__)

MESHIO_KIND = {"quad8": "CPE8", "triangle6": "CPE6"}  # meshio cell type -> Mesh.kind
KIND_MESHIO = {v: k for k, v in MESHIO_KIND.items()}
SENSOR_PREFIX = "sensor:"
DUPLICATE_TOLERANCE = 1e-9  # nodes closer than this times the mesh diagonal coincide
_ALLOWED_CELLS = (
    "2D cells all quad8 (CPE8) or all triangle6 (CPE6): second-order incomplete elements "
    "(gmsh: Mesh.ElementOrder = 2, Mesh.SecondOrderIncomplete = 1)"
)


# ---------------------------------------------------------------------------------------------
# checks
# ---------------------------------------------------------------------------------------------

def check_mesh(mesh: Mesh, source: str = "mesh", *, reorient: bool = False) -> Mesh:
    """Check a mesh; return it (or, with ``reorient``, a copy with clockwise elements flipped).

    Raises :class:`CaseError` naming ``source`` for unused nodes, coincident nodes and inverted
    elements (``det J <= 0`` at a Gauss point; the element index is named). ``reorient=True``
    renumbers elements that are entirely clockwise instead of refusing them.
    """
    n = mesh.n_node
    if mesh.nodes.ndim != 2 or mesh.nodes.shape[1] != 2 or not np.all(np.isfinite(mesh.nodes)):
        raise CaseError(f"{source}: nodes", f"array of shape {mesh.nodes.shape}", "finite (n, 2) coordinates [m]")
    if mesh.n_elem == 0:
        raise CaseError(f"{source}: elements", 0, "at least one element")
    el = mesh.elements
    if el.min() < 0 or el.max() >= n:
        raise CaseError(f"{source}: elements", f"node index {int(el.min() if el.min() < 0 else el.max())}",
                        f"node indices in [0, {n})")
    used = np.zeros(n, dtype=bool)
    used[el.ravel()] = True
    if not used.all():
        idx = np.flatnonzero(~used)
        raise CaseError(f"{source}: nodes", f"{len(idx)} unused (first: {idx[:5].tolist()})",
                        "every node in at least one element (remove the others)")
    same = np.array([len(set(row)) for row in el.tolist()]) < el.shape[1]
    if same.any():
        e = int(np.flatnonzero(same)[0])
        raise CaseError(f"{source}: element {e}", el[e].tolist(), "distinct nodes in each element")
    from scipy.spatial import cKDTree  # lazy: 90 ms at import, for a mesh file's check only

    span = float(np.linalg.norm(mesh.nodes.max(axis=0) - mesh.nodes.min(axis=0)))
    pairs = cKDTree(mesh.nodes).query_pairs(DUPLICATE_TOLERANCE * max(span, 1e-300), output_type="ndarray")
    if len(pairs):
        i, j = (int(v) for v in pairs[np.lexsort(pairs.T[::-1])][0])
        x, y = mesh.nodes[i]
        raise CaseError(f"{source}: nodes", f"nodes {i} and {j} both at ({x:.6g}, {y:.6g})",
                        "distinct node positions (merge duplicate nodes)")
    det = jacobian_determinants(mesh)
    bad = np.any(det <= 0.0, axis=1)
    if bad.any() and reorient:
        flip = np.all(det < 0.0, axis=1)
        if flip.any():
            mesh = replace(mesh, elements=orient_counterclockwise(mesh.nodes, el, mesh.kind))
            log.info("%s: %d clockwise elements renumbered counter-clockwise", source, int(flip.sum()))
            bad = bad & ~flip
    if bad.any():
        e = int(np.flatnonzero(bad)[0])
        raise CaseError(
            f"{source}: element {e}", f"det J = {det[e].min():.3g} at a Gauss point (nodes {el[e].tolist()})",
            "counter-clockwise elements with det J > 0 at every Gauss point"
            + ("" if reorient else " (reorient=True renumbers clockwise elements)"),
        )
    return mesh


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------

def _named_cells(m) -> dict[str, list[tuple[int, np.ndarray]]]:
    """name -> [(cell block index, cell indices in the block)] from meshio cell sets or gmsh tags."""
    out: dict[str, list[tuple[int, np.ndarray]]] = {}
    names = [k for k in m.cell_sets if not k.startswith("gmsh:")]
    if names:
        for name in names:
            for b, idx in enumerate(m.cell_sets[name]):
                if idx is not None and len(idx):
                    out.setdefault(name, []).append((b, np.asarray(idx, dtype=np.int64)))
    elif "gmsh:physical" in m.cell_data and m.field_data:
        phys = m.cell_data["gmsh:physical"]
        for name, value in m.field_data.items():
            value = np.asarray(value).ravel()
            if len(value) < 2:
                continue
            tag, dim = int(value[0]), int(value[1])
            for b, block in enumerate(m.cells):
                if block.dim == dim:
                    idx = np.flatnonzero(np.asarray(phys[b]) == tag)
                    if len(idx):
                        out.setdefault(name, []).append((b, idx))
    return out


# Abaqus plane elements meshio 5.3 does not map (node order = meshio's quad8 / triangle6)
_ABAQUS_PLANE = {
    **{k: "quad8" for k in ("CPE8", "CPE8R", "CPE8H", "CPE8RH", "CPS8", "CPS8R", "CPEG8", "CPEG8R")},
    **{k: "triangle6" for k in ("CPE6", "CPE6H", "CPE6M", "CPE6MH", "CPS6", "CPS6M", "CPEG6")},
}


def _meshio_read(path: Path, file_format: str | None, label: str):
    """meshio's reader without its terminal output and ``sys.exit`` on failure."""
    # lazy: meshio takes 45 ms to import, needed for a mesh file only
    import meshio
    from meshio._helpers import _filetypes_from_path, reader_map

    try:
        formats = [file_format] if file_format else _filetypes_from_path(path)
    except meshio.ReadError as exc:
        raise CaseError(label, path.suffix, f"a format meshio reads ({exc})") from None
    if "abaqus" in formats:
        from meshio.abaqus import _abaqus  # lazy: with meshio, above

        for key, value in _ABAQUS_PLANE.items():
            _abaqus.abaqus_to_meshio_type.setdefault(key, value)
    reasons = []
    for fmt in formats:
        if fmt not in reader_map:
            raise CaseError(f"{label}: format", fmt, f"one of {', '.join(sorted(reader_map))}")
        out, err = io.StringIO(), io.StringIO()
        try:
            with redirect_stdout(out), redirect_stderr(err):
                m = reader_map[fmt](str(path))
        except Exception as exc:  # a reader failing in any way means: not a mesh file it can read
            reasons.append(f"{fmt}: {type(exc).__name__}: {exc}")
            continue
        finally:
            for text in (out.getvalue(), err.getvalue()):
                if text.strip():
                    log.warning("meshio (%s): %s", path.name, text.strip())
        return m
    raise CaseError(label, "; ".join(reasons)[:300], "a mesh file meshio can read")


def read_mesh(
    path: str | Path,
    *,
    required_node_sets: Iterable[str] = (),
    required_element_sets: Iterable[str] = (),
    scale: float = 1.0,
    reorient: bool = False,
    file_format: str | None = None,
) -> Mesh:
    """Read a 2D quadratic mesh with named regions (see the module docstring).

    ``scale`` [m per file unit] converts the coordinates; ``required_node_sets`` /
    ``required_element_sets`` name regions that must be present; ``reorient`` renumbers
    clockwise elements instead of refusing them; ``file_format`` is passed to meshio.
    """
    path = Path(path)
    label = f"mesh file {path}"
    required_node_sets = (required_node_sets,) if isinstance(required_node_sets, str) else tuple(required_node_sets)
    required_element_sets = ((required_element_sets,) if isinstance(required_element_sets, str)
                             else tuple(required_element_sets))
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise CaseError(f"{label}: scale", scale, "a number > 0 [m per file unit]") from None
    if not (math.isfinite(scale) and scale > 0.0):
        raise CaseError(f"{label}: scale", scale, "a number > 0 [m per file unit]")
    if not path.is_file():
        raise CaseError(label, "not found", "an existing mesh file")
    m = _meshio_read(path, file_format, label)

    blocks2d = [b for b, blk in enumerate(m.cells) if blk.dim >= 2]
    types = sorted({m.cells[b].type for b in blocks2d})
    if not types:
        raise CaseError(f"{label}: cells", [blk.type for blk in m.cells], _ALLOWED_CELLS)
    for tp in types:
        if tp not in MESHIO_KIND:
            raise CaseError(f"{label}: cells", tp, _ALLOWED_CELLS)
    if len(types) > 1:
        raise CaseError(f"{label}: cells", types, "one element kind per mesh: " + _ALLOWED_CELLS)
    kind = MESHIO_KIND[types[0]]

    points = np.asarray(m.points, dtype=float)
    if points.ndim != 2 or points.shape[1] not in (2, 3):
        raise CaseError(f"{label}: nodes", f"shape {points.shape}", "2D or 3D coordinates")
    if points.shape[1] == 3:
        span = float(np.ptp(points[:, :2], axis=0).max()) if len(points) else 0.0
        if np.abs(points[:, 2]).max(initial=0.0) > 1e-9 * max(span, 1e-300):
            raise CaseError(f"{label}: nodes", "z != 0", "a planar mesh in the x-y plane (z = 0)")
    nodes = points[:, :2] * scale

    offset = {}
    parts = []
    n_el = 0
    for b in blocks2d:
        offset[b] = n_el
        data = np.asarray(m.cells[b].data, dtype=np.int64)
        parts.append(data)
        n_el += len(data)
    elements = np.concatenate(parts)
    # an element listed again (MSH 2.2 repeats an element once per physical group) is one element
    element_of = np.arange(len(elements))
    _, first, inverse = np.unique(elements, axis=0, return_index=True, return_inverse=True)
    if len(first) < len(elements):
        keep = np.sort(first)
        renum = np.empty(len(elements), dtype=np.int64)
        renum[keep] = np.arange(len(keep))
        element_of = renum[first[inverse.ravel()]]
        log.debug("%s: %d repeated elements merged", label, len(elements) - len(keep))
        elements = elements[keep]
    twins = np.unique(np.sort(elements, axis=1), axis=0, return_index=True)[1]
    if len(twins) < len(elements):
        e = int(np.setdiff1d(np.arange(len(elements)), twins)[0])
        raise CaseError(f"{label}: element {e}", elements[e].tolist(),
                        "distinct elements (another element has the same nodes)")

    element_sets: dict[str, np.ndarray] = {}
    node_sets: dict[str, np.ndarray] = {}
    sensors: dict[str, int] = {}
    for name, members in _named_cells(m).items():
        els = [offset[b] + idx for b, idx in members if b in offset]
        low = [np.asarray(m.cells[b].data, dtype=np.int64)[idx].ravel() for b, idx in members if b not in offset]
        if els:
            element_sets[name] = np.unique(element_of[np.concatenate(els)])
        if low:
            ids = np.unique(np.concatenate(low))
            if name.startswith(SENSOR_PREFIX):
                if len(ids) != 1:
                    raise CaseError(f"{label}: {name}", f"{len(ids)} nodes", "a sensor region holds one node")
                sensors[name[len(SENSOR_PREFIX):]] = int(ids[0])
            else:
                node_sets[name] = ids
    for name, ids in m.point_sets.items():
        ids = np.unique(np.asarray(ids, dtype=np.int64))
        node_sets[name] = np.union1d(node_sets[name], ids) if name in node_sets else ids

    missing = [s for s in required_node_sets if s not in node_sets]
    if missing:
        raise CaseError(f"{label}: node sets", missing,
                        f"named regions (1D/0D physical groups) {list(required_node_sets)}; "
                        f"the file has {sorted(node_sets) or 'none'}")
    missing = [s for s in required_element_sets if s not in element_sets]
    if missing:
        raise CaseError(f"{label}: element sets", missing,
                        f"named regions (2D physical groups) {list(required_element_sets)}; "
                        f"the file has {sorted(element_sets) or 'none'}")

    mesh = Mesh(
        nodes=nodes,
        elements=elements,
        kind=kind,
        element_sets=element_sets,
        node_sets=node_sets,
        sensors=sensors,
        info={"source": str(path), "scale": scale},
    )
    return check_mesh(mesh, label, reorient=reorient)


# ---------------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------------

def write_msh(mesh: Mesh, path: str | Path, *, binary: bool = False) -> Path:
    """Write ``mesh`` as gmsh MSH 2.2 with its sets and sensors as physical groups; return the path."""
    import meshio  # lazy: 45 ms at import, needed to write a mesh file only

    path = Path(path)
    label = f"mesh file {path}"
    cells: list[tuple[str, np.ndarray]] = []
    physical: list[np.ndarray] = []
    geometrical: list[np.ndarray] = []
    field_data: dict[str, np.ndarray] = {}
    next_tag = 1
    next_entity = {0: 1, 1: 1}

    # elements: each once, in order, with the tag of its first set (contiguous runs); an element
    # in further sets is written again with their tags, as gmsh does in MSH 2.2
    owner = np.zeros(mesh.n_elem, dtype=np.int64)
    extra: list[tuple[int, np.ndarray]] = []
    for name, ids in mesh.element_sets.items():
        ids = np.unique(np.asarray(ids, dtype=np.int64))
        taken = owner[ids] != 0
        owner[ids[~taken]] = next_tag
        if taken.any():
            extra.append((next_tag, ids[taken]))
        field_data[name] = np.array([next_tag, 2])
        next_tag += 1
    unnamed = next_tag  # the gmsh surface of the elements in no set (no physical group)
    cut = np.flatnonzero(np.diff(owner)) + 1
    for run in np.split(np.arange(mesh.n_elem), cut):
        tag = int(owner[run[0]])
        cells.append((KIND_MESHIO[mesh.kind], mesh.elements[run]))
        physical.append(np.full(len(run), tag))
        geometrical.append(np.full(len(run), tag if tag else unnamed))
    for tag, ids in extra:
        cells.append((KIND_MESHIO[mesh.kind], mesh.elements[ids]))
        physical.append(np.full(len(ids), tag))
        geometrical.append(np.full(len(ids), tag))

    def points_block(ids: np.ndarray, tag: int):
        cells.append(("vertex", ids.reshape(-1, 1)))
        physical.append(np.full(len(ids), tag))
        # one gmsh point entity per node (a gmsh point holds one node)
        geometrical.append(np.arange(next_entity[0], next_entity[0] + len(ids)))
        next_entity[0] += len(ids)

    for name, ids in mesh.node_sets.items():
        ids = np.unique(np.asarray(ids, dtype=np.int64))
        _, _, faces = boundary_faces(mesh, ids)
        if len(faces) and np.array_equal(np.unique(faces), ids):
            field_data[name] = np.array([next_tag, 1])
            cells.append(("line3", faces))
            physical.append(np.full(len(faces), next_tag))
            geometrical.append(np.full(len(faces), next_entity[1]))
            next_entity[1] += 1
        else:
            field_data[name] = np.array([next_tag, 0])
            points_block(ids, next_tag)
        next_tag += 1
    for name, node in mesh.sensors.items():
        field_data[SENSOR_PREFIX + name] = np.array([next_tag, 0])
        points_block(np.array([node]), next_tag)
        next_tag += 1

    out = meshio.Mesh(
        points=np.column_stack([mesh.nodes, np.zeros(mesh.n_node)]),
        cells=cells,
        cell_data={"gmsh:physical": physical, "gmsh:geometrical": geometrical},
        field_data=field_data,
    )
    buf = io.StringIO()
    with redirect_stderr(buf):
        meshio.write(path, out, file_format="gmsh22", binary=binary)
    if buf.getvalue().strip():
        log.warning("meshio (%s): %s", path.name, buf.getvalue().strip())
    return path


# ---------------------------------------------------------------------------------------------
# sensors
# ---------------------------------------------------------------------------------------------

def sensor_at(mesh: Mesh, x: float, y: float, name: str = "sensor", tol: float | None = None) -> int:
    """The node nearest to (x, y) [m].

    Raises :class:`CaseError` if it is farther than ``tol`` [m]; by default half the longest
    corner-to-corner edge of the elements around that node (any point inside the mesh passes).
    """
    try:
        q = np.array([float(x), float(y)])
    except (TypeError, ValueError):
        raise CaseError(f"sensor.{name}", (x, y), "a point (x, y) [m]") from None
    if not np.all(np.isfinite(q)):
        raise CaseError(f"sensor.{name}", (x, y), "a finite point (x, y) [m]")
    d2 = np.sum((mesh.nodes - q) ** 2, axis=1)
    i = int(np.argmin(d2))
    dist = math.sqrt(float(d2[i]))
    if tol is None:
        around = np.flatnonzero(np.any(mesh.elements == i, axis=1))
        corners = mesh.elements[around][:, : 4 if mesh.kind == "CPE8" else 3]
        xc = mesh.nodes[corners]
        edges = np.linalg.norm(xc - np.roll(xc, -1, axis=1), axis=2)
        tol = 0.5 * float(edges.max())
    if dist > tol:
        raise CaseError(f"sensor.{name}", (float(x), float(y)),
                        f"a point within {tol:.3g} m of a node (nearest: node {i} at "
                        f"({mesh.nodes[i, 0]:.6g}, {mesh.nodes[i, 1]:.6g}), {dist:.3g} m away)")
    return i


def with_sensors(mesh: Mesh, sensors: Mapping[str, int | tuple[float, float]], tol: float | None = None) -> Mesh:
    """A copy of ``mesh`` with named sensors added (or replaced).

    Each value is a node index or a point (x, y) [m] (its nearest node, see :func:`sensor_at`).
    """
    new = dict(mesh.sensors)
    for name, where in sensors.items():
        if isinstance(where, (int, np.integer)) and not isinstance(where, bool):
            if not 0 <= int(where) < mesh.n_node:
                raise CaseError(f"sensor.{name}", where, f"a node index in [0, {mesh.n_node})")
            new[name] = int(where)
        else:
            try:
                x, y = where
            except (TypeError, ValueError):
                raise CaseError(f"sensor.{name}", where, "a node index or a point (x, y) [m]") from None
            new[name] = sensor_at(mesh, x, y, name, tol)
    return replace(mesh, sensors=new)
