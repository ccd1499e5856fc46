"""Rigid analytic indenters (fingersim.model.fe.indenters) against closed forms: distances to lines
and circles, zero gap on the surface, the sign across it, the normal as the gradient of the gap
and the linearisation's derivatives by finite differences, curvatures, C1 joints, the mirror of
``side``, rigid motion, the braille dot and the tabulated profile as specified, the global
optimality of the closest point against a dense sampling, and the placing just touching."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fingersim.model.fe.indenters import (
    SEARCH_WINDOW,
    Braille,
    Cylinder,
    Flat,
    Grating,
    Profile,
    Wedge,
    touching_position,
)

EPS = np.finfo(float).eps
R_CYL = 5e-3  # [m]
WEDGE = dict(angle=math.radians(60.0), tip_radius=0.4e-3)  # [rad], [m]
BRAILLE = dict(dot_height=0.48e-3, base_diameter=1.44e-3, pitch=2.34e-3, dots=3, fillet_radius=0.1e-3)  # [m]
GRATING = dict(wavelength=1.0e-3, amplitude=0.1e-3, extent=5.0e-3)  # [m]
PROFILE_X = np.array([-3.0, -2.0, -1.2, -0.5, 0.0, 0.4, 1.1, 2.0, 3.0]) * 1e-3  # [m]
PROFILE_Y = np.array([0.0, 0.05, 0.3, 0.45, 0.5, 0.42, 0.2, 0.1, 0.08]) * 1e-3  # [m]


def make(name: str, side: str = "below", position=(0.0, 0.0)):
    if name == "flat":
        return Flat(side, position)
    if name == "cylinder":
        return Cylinder(R_CYL, side, position)
    if name == "wedge":
        return Wedge(**WEDGE, side=side, position=position)
    if name == "braille":
        return Braille(**BRAILLE, side=side, position=position)
    if name == "grating":
        return Grating(**GRATING, side=side, position=position)
    return Profile(PROFILE_X, PROFILE_Y, side, position)


SHAPES = ("flat", "cylinder", "wedge", "braille", "grating", "profile")


def joints(name: str) -> np.ndarray:
    """Own-frame x [m] of the joints between the surface's pieces (where the curvature jumps)."""
    if name == "wedge":
        x = WEDGE["tip_radius"] * math.cos(WEDGE["angle"] / 2)
        return np.array([-x, x])
    if name == "braille":
        b = make("braille")
        xt = b.cap_radius * math.sin(b.cap_angle)
        return np.sort(np.concatenate([b.centres + o for o in (-b.footprint, -xt, xt, b.footprint)]))
    if name == "grating":
        return np.array([-GRATING["extent"] / 2, GRATING["extent"] / 2])
    if name == "profile":
        return PROFILE_X.copy()
    return np.zeros(0)


def radius_min(name: str) -> float:
    """[m] the smallest radius of curvature of the surface (inf for a flat)."""
    if name == "cylinder":
        return R_CYL
    if name == "wedge":
        return WEDGE["tip_radius"]
    if name == "braille":
        return BRAILLE["fillet_radius"]
    if name == "grating":
        return 1.0 / (GRATING["amplitude"] * (2 * math.pi / GRATING["wavelength"]) ** 2)
    if name == "profile":
        c = make("profile").closest(surface_points("profile", np.linspace(-4e-3, 4e-3, 20001)))
        return 1.0 / np.abs(c.curvature).max()
    return math.inf


def surface_points(name: str, x: np.ndarray, ind=None) -> np.ndarray:
    """Own-frame surface points (n, 2) [m] over x (side below, position 0)."""
    ind = make(name) if ind is None else ind
    return np.column_stack((x, ind.height(x)))


def along(name: str, n: int, draw: int = 0, margin: float = 1e-6) -> np.ndarray:
    """n own-frame x [m] over the interesting part of the surface, at least ``margin`` [m] from
    every joint (a finite-difference stencil there sees the jump of the curvature)."""
    span = {"cylinder": 0.9 * R_CYL, "wedge": 2e-3, "braille": 4e-3, "grating": 3.5e-3, "profile": 4e-3}.get(name, 3e-3)
    x = np.random.default_rng(draw).uniform(-span, span, 4 * n)
    j = joints(name)
    if len(j):
        x = x[np.min(np.abs(x[:, None] - j[None, :]), axis=1) > margin]
    return x[:n]


def near(name: str, n: int, draw: int = 0):
    """Points (n, 2) [m] within 0.2 x the smallest radius of curvature (and 0.3 mm) of the
    surface, on both sides, away from the joints: (points, their surface points, offsets)."""
    ind = make(name)
    x = along(name, n, draw)
    c = ind.closest(surface_points(name, x, ind))
    reach = min(0.2 * radius_min(name), 0.3e-3)
    off = np.random.default_rng(draw + 1).uniform(-reach, reach, len(x))
    return c.point + off[:, None] * c.normal, c.point, off


# ---- closed forms ----------------------------------------------------------------------------

def test_flat_is_the_line_through_its_reference_point():
    X = np.random.default_rng(3).uniform(-5e-3, 5e-3, (50, 2))
    p, u = np.array([1e-3, 2e-3]), np.array([0.3e-3, -0.5e-3])
    c = Flat("below", p).closest(X, u)
    y0 = p[1] + u[1]
    np.testing.assert_array_equal(c.g, X[:, 1] - y0)
    np.testing.assert_allclose(c.point, np.column_stack((X[:, 0], np.full(50, y0))), rtol=0, atol=4 * EPS * 1e-2)
    np.testing.assert_array_equal(c.normal, np.tile([0.0, 1.0], (50, 1)))
    np.testing.assert_array_equal(c.tangent, np.tile([1.0, 0.0], (50, 1)))
    np.testing.assert_array_equal(c.curvature, 0.0)
    np.testing.assert_allclose(c.s, X[:, 0] - p[0] - u[0], rtol=0, atol=4 * EPS * 5e-3)


def test_cylinder_distance_normal_curvature_and_arc_length_are_the_circles():
    X = np.random.default_rng(4).uniform(-8e-3, 8e-3, (200, 2))
    p = np.array([0.5e-3, -1e-3])
    c = Cylinder(R_CYL, "below", p).closest(X)
    C = p + [0.0, -R_CYL]
    v = X - C
    r = np.linalg.norm(v, axis=1)
    np.testing.assert_allclose(c.g, r - R_CYL, rtol=0, atol=8 * EPS * 1e-2)
    np.testing.assert_allclose(c.normal, v / r[:, None], rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(c.point, C + R_CYL * v / r[:, None], rtol=0, atol=8 * EPS * 1e-2)
    np.testing.assert_array_equal(c.curvature, 1.0 / R_CYL)
    np.testing.assert_allclose(c.s, R_CYL * np.arctan2(v[:, 0], v[:, 1]), rtol=0, atol=8 * EPS * 2e-2)


def test_wedge_flanks_are_lines_and_its_tip_a_circle():
    w = make("wedge")
    beta, r = WEDGE["angle"] / 2, WEDGE["tip_radius"]
    C = np.array([0.0, -r])
    n_right = np.array([math.cos(beta), math.sin(beta)])
    T = C + r * n_right  # right tangent point
    d = np.array([math.sin(beta), -math.cos(beta)])  # down the right flank
    rng = np.random.default_rng(5)
    # points in the right flank's normal band: distance to the line
    P = T + rng.uniform(1e-5, 3e-3, 100)[:, None] * d + rng.uniform(-0.3e-3, 0.3e-3, 100)[:, None] * n_right
    c = w.closest(P)
    np.testing.assert_allclose(c.g, (P - T) @ n_right, rtol=0, atol=16 * EPS * 1e-2)
    np.testing.assert_allclose(c.normal, np.tile(n_right, (100, 1)), rtol=0, atol=4 * EPS)
    np.testing.assert_array_equal(c.curvature, 0.0)
    np.testing.assert_allclose(c.s, r * (math.pi / 2 - beta) + (P - T) @ d, rtol=0, atol=16 * EPS * 1e-2)
    # points in the tip's normal cone: distance to the circle
    phi = rng.uniform(-(math.pi / 2 - beta), math.pi / 2 - beta, 100)
    u = np.column_stack((np.sin(phi), np.cos(phi)))
    P = C + (r + rng.uniform(-0.5 * r, 0.5e-3, 100))[:, None] * u
    c = w.closest(P)
    np.testing.assert_allclose(c.g, np.linalg.norm(P - C, axis=1) - r, rtol=0, atol=16 * EPS * 1e-2)
    np.testing.assert_allclose(c.normal, u, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(c.curvature, 1.0 / r)
    np.testing.assert_allclose(c.s, r * phi, rtol=0, atol=16 * EPS * 1e-2)


def test_braille_dot_has_the_height_and_base_width_given():
    h, b, pitch, rf = (BRAILLE[k] for k in ("dot_height", "base_diameter", "pitch", "fillet_radius"))
    br = make("braille")
    # the cap is the circle through (+-b/2, 0) and (0, h): R = (h^2 + b^2/4) / (2h)
    R = (h * h + b * b / 4) / (2 * h)
    assert math.isclose(R - math.sqrt(R * R - b * b / 4), h, rel_tol=1e-14)  # that circle has chord b at y = 0
    np.testing.assert_allclose(br.centres, [-pitch, 0.0, pitch], rtol=0, atol=1e-18)
    for c0 in br.centres:
        assert br.height(np.array([c0]))[0] == pytest.approx(h, rel=1e-14)  # the dot's top
        xt = br.cap_radius * math.sin(br.cap_angle)
        dx = np.linspace(-xt, xt, 101) * (1 - 1e-12)
        np.testing.assert_allclose(br.height(c0 + dx), (h - R) + np.sqrt(R * R - dx * dx), rtol=0, atol=1e-18)
        c = br.closest(surface_points("braille", c0 + dx, br))
        np.testing.assert_allclose(c.curvature, 1.0 / R, rtol=1e-14)
        # the fillet: curvature -1/r_f, meets the flat at d = sqrt(b^2/4 + 2 r_f h)
        d = math.sqrt(b * b / 4 + 2 * rf * h)
        mid = np.array([c0 + 0.5 * (xt + d), c0 - 0.5 * (xt + d)])
        np.testing.assert_allclose(br.closest(surface_points("braille", mid, br)).curvature, -1.0 / rf, rtol=1e-14)
        assert np.all(br.height(c0 + np.array([-d, d]) * (1 + 1e-9)) == 0.0)
        assert np.all(br.height(c0 + np.array([-d, d]) * (1 - 1e-6)) > 0.0)
    assert float(br.height(np.linspace(-4e-3, 4e-3, 100001)).max()) == pytest.approx(h, rel=1e-9)


def test_grating_curvature_at_crests_and_troughs_and_its_flats():
    A, lam, L = GRATING["amplitude"], GRATING["wavelength"], GRATING["extent"]
    k = 2 * math.pi / lam
    g = make("grating")
    crests = np.arange(-2, 3) * lam
    troughs = np.array([-1.5, -0.5, 0.5, 1.5]) * lam
    flats = np.array([-L / 2 - 1e-3, L / 2 + 1e-3])
    c = g.closest(surface_points("grating", np.concatenate((crests, troughs, flats)), g))
    np.testing.assert_allclose(c.curvature[:5], A * k * k, rtol=1e-13)
    np.testing.assert_allclose(c.curvature[5:9], -A * k * k, rtol=1e-13)
    np.testing.assert_array_equal(c.curvature[9:], 0.0)
    np.testing.assert_allclose(c.point[:5, 1], A, rtol=1e-15)
    np.testing.assert_allclose(c.point[9:, 1], -A, rtol=1e-15)


@pytest.mark.parametrize("x", [0.0, 0.3e-3, -0.77e-3, 2.4e-3, 2.5e-3, -3.1e-3])
def test_grating_arc_length_is_the_elliptic_integral(x):
    A, lam, L = GRATING["amplitude"], GRATING["wavelength"], GRATING["extent"]
    k = 2 * math.pi / lam
    ref = quad(lambda t: math.hypot(1.0, A * k * math.sin(k * t)), 0.0, min(abs(x), L / 2), epsabs=0, epsrel=1e-13,
               limit=200)[0]
    ref = math.copysign(ref + max(abs(x) - L / 2, 0.0), x)
    g = make("grating")
    s = g.closest(surface_points("grating", np.array([x]), g)).s[0]
    assert s == pytest.approx(ref, rel=1e-12, abs=1e-19)


@pytest.mark.parametrize("x", [-3.5e-3, -2.5e-3, -0.2e-3, 0.0, 1.7e-3, 3.0e-3, 3.6e-3])
def test_profile_arc_length_is_the_integral_of_the_line_element(x):
    p = make("profile")

    def element(t):
        return math.hypot(1.0, float(p._h(np.array([t]))[1][0]))

    ref = quad(element, 0.0, x, points=[k for k in PROFILE_X if min(0, x) < k < max(0, x)], epsabs=0,
               epsrel=1e-13, limit=400)[0]
    s = p.closest(surface_points("profile", np.array([x]), p)).s[0]
    assert s == pytest.approx(ref, rel=1e-12, abs=1e-19)


def test_profile_passes_through_its_points_and_continues_along_its_end_tangents():
    p = make("profile")
    np.testing.assert_allclose(p.height(PROFILE_X), PROFILE_Y, rtol=0, atol=4 * EPS * 1e-3)
    for end, sign in ((0, -1), (-1, 1)):
        x0 = PROFILE_X[end]
        slope = p._h(np.array([x0]))[1][0]
        xs = x0 + sign * np.array([1e-4, 1e-3, 5e-3])
        np.testing.assert_allclose(p.height(xs), PROFILE_Y[end] + slope * (xs - x0), rtol=0, atol=1e-18)
    # shape-preserving: where the data are monotone, so is the surface (no overshoot)
    x = np.linspace(PROFILE_X[0], PROFILE_X[4], 2001)
    assert np.all(np.diff(p.height(x)) >= -1e-18)
    x = np.linspace(PROFILE_X[4], PROFILE_X[-1], 2001)
    assert np.all(np.diff(p.height(x)) <= 1e-18)


# ---- every shape -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", SHAPES)
def test_a_point_on_the_surface_has_zero_gap_and_is_its_own_closest_point(name):
    ind = make(name)
    x = np.concatenate((along(name, 200, margin=0.0), joints(name)))
    P = surface_points(name, x, ind)
    c = ind.closest(P)
    scale = 1e-2  # [m] coordinates are millimetres: round-off of a coordinate is eps x 1e-2 m
    np.testing.assert_allclose(c.g, 0.0, rtol=0, atol=16 * EPS * scale)
    np.testing.assert_allclose(c.point, P, rtol=0, atol=16 * EPS * scale)
    np.testing.assert_allclose(np.linalg.norm(c.normal, axis=1), 1.0, rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(c.tangent, np.column_stack((c.normal[:, 1], -c.normal[:, 0])), rtol=0, atol=0)


@pytest.mark.parametrize("name", SHAPES)
def test_the_gap_is_the_signed_offset_along_the_normal(name):
    """A point at distance delta along the normal (within the radius of curvature) has
    g = delta: positive outside, negative inside, and the same closest point."""
    ind = make(name)
    c0 = ind.closest(surface_points(name, along(name, 200, margin=0.0), ind))
    for delta in (1e-9, 1e-6, min(0.5 * radius_min(name), 0.3e-3)):
        for sign in (1.0, -1.0):
            c = ind.closest(c0.point + sign * delta * c0.normal)
            np.testing.assert_allclose(c.g, sign * delta, rtol=1e-9, atol=16 * EPS * 1e-2)
            np.testing.assert_allclose(c.point, c0.point, rtol=0, atol=1e-9 * delta + 16 * EPS * 1e-2)


def _fd(fun, X: np.ndarray, eps: float) -> np.ndarray:
    """4th-order central differences of fun (n, ...) at X (n, 2) along x and y: (n, ..., 2)."""
    out = []
    for e in (np.array([eps, 0.0]), np.array([0.0, eps])):
        out.append((-fun(X + 2 * e) + 8 * fun(X + e) - 8 * fun(X - e) + fun(X - 2 * e)) / (12 * eps))
    return np.stack(out, axis=-1)


FD_STEP = 1e-7  # [m]
# 4th-order central differences with step e: truncation ~ (e / rho)^4 <= 1e-12 for rho >= 0.1 mm;
# round-off ~ 1.5 x (a value's round-off, 16 eps x 1e-2 m) / e ~ 5e-11 (relative to 1 for the normal)
FD_TOL = 1e-9


@pytest.mark.parametrize("name", SHAPES)
def test_the_normal_is_the_gradient_of_the_gap(name):
    ind = make(name)
    X, _, _ = near(name, 150)
    grad = _fd(lambda Z: ind.closest(Z).g, X, FD_STEP)  # (n, 2)
    np.testing.assert_allclose(grad, ind.closest(X).normal, rtol=0, atol=FD_TOL)


@pytest.mark.parametrize("name", SHAPES)
def test_the_linearisation_derivatives_of_s_and_of_the_normal(name):
    """ds/dX = t / (1 + kappa g) and dn/dX = kappa / (1 + kappa g) t t^T (module docstring)."""
    ind = make(name)
    X, _, _ = near(name, 150, draw=7)
    c = ind.closest(X)
    factor = 1.0 / (1.0 + c.curvature * c.g)
    np.testing.assert_allclose(_fd(lambda Z: ind.closest(Z).s, X, FD_STEP), factor[:, None] * c.tangent,
                               rtol=0, atol=FD_TOL)
    dn = _fd(lambda Z: ind.closest(Z).normal, X, FD_STEP)  # (n, 2, 2): dn_i/dX_j
    expected = (c.curvature * factor)[:, None, None] * c.tangent[:, :, None] * c.tangent[:, None, :]
    rho = radius_min(name)
    np.testing.assert_allclose(dn * min(rho, 1.0), expected * min(rho, 1.0), rtol=0, atol=FD_TOL)


@pytest.mark.parametrize("name", [n for n in SHAPES if len(joints(n))])
def test_the_surface_is_c1_across_every_joint(name):
    """On both sides of each joint, at distance delta along x, the points, the normals and the
    tangents differ by O(delta) (bounded by the largest curvature), never by a kink's angle."""
    ind = make(name)
    kappa_max = 1.0 / radius_min(name)
    for delta in (1e-6, 1e-8, 1e-10):
        for xj in joints(name):
            P = surface_points(name, np.array([xj - delta, xj + delta]), ind)
            c = ind.closest(P)
            gap = np.linalg.norm(P[1] - P[0])
            assert gap <= 2 * delta * 4.0 + 1e-18  # C0, with slopes below 3 here
            assert np.linalg.norm(c.normal[1] - c.normal[0]) <= kappa_max * gap * 1.01 + 1e-14, (xj, delta)
            assert np.linalg.norm(c.tangent[1] - c.tangent[0]) <= kappa_max * gap * 1.01 + 1e-14
            # s is continuous, the arc length: chord <= arc <= chord (1 + kappa^2 chord^2 / 24)
            assert -64 * EPS * 1e-2 <= (c.s[1] - c.s[0]) - gap <= kappa_max ** 2 * gap ** 3 / 24 + 64 * EPS * 1e-2


@pytest.mark.parametrize("name", SHAPES)
def test_side_above_is_the_mirror_image(name):
    X = np.random.default_rng(11).uniform(-3e-3, 3e-3, (120, 2))
    M = np.array([1.0, -1.0])
    p, u = np.array([0.4e-3, 0.7e-3]), np.array([-0.2e-3, 0.1e-3])
    below = make(name, "below", p).closest(X, u)
    above = make(name, "above", p * M).closest(X * M, u * M)
    np.testing.assert_allclose(above.g, below.g, rtol=0, atol=16 * EPS * 1e-2)
    np.testing.assert_allclose(above.point, below.point * M, rtol=0, atol=16 * EPS * 1e-2)
    np.testing.assert_allclose(above.normal, below.normal * M, rtol=0, atol=1e-13)
    np.testing.assert_allclose(above.tangent, -below.tangent * M, rtol=0, atol=1e-13)
    np.testing.assert_allclose(above.curvature, below.curvature, rtol=1e-12)
    np.testing.assert_allclose(above.s, -below.s, rtol=0, atol=16 * EPS * 1e-2)
    x = np.linspace(-3e-3, 3e-3, 61)
    np.testing.assert_allclose(make(name, "above", p * M).surface_height(x, u * M),
                               -make(name, "below", p).surface_height(x, u), rtol=0, atol=16 * EPS * 1e-2)
    flat_above = Flat("above").closest(np.array([[0.0, -1e-3]]))
    np.testing.assert_array_equal(flat_above.normal, [[0.0, -1.0]])  # outward: down, to the finger
    np.testing.assert_array_equal(flat_above.tangent, [[-1.0, 0.0]])
    assert flat_above.g[0] == 1e-3


@pytest.mark.parametrize("name", SHAPES)
def test_displacement_moves_the_surface_rigidly(name):
    X = np.random.default_rng(12).uniform(-3e-3, 3e-3, (120, 2))
    u = np.array([0.37e-3, -0.61e-3])
    for side in ("below", "above"):
        ind = make(name, side, (0.1e-3, 0.2e-3))
        a, b = ind.closest(X), ind.closest(X + u, u)
        np.testing.assert_allclose(b.g, a.g, rtol=0, atol=32 * EPS * 1e-2)
        np.testing.assert_allclose(b.point, a.point + u, rtol=0, atol=32 * EPS * 1e-2)
        np.testing.assert_allclose(b.normal, a.normal, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.s, a.s, rtol=0, atol=32 * EPS * 1e-2)
        x = np.linspace(-3e-3, 3e-3, 61)
        np.testing.assert_allclose(ind.surface_height(x + u[0], u), ind.surface_height(x) + u[1], rtol=0,
                                   atol=32 * EPS * 1e-2)
        c = ind.placed(ind.position + u).closest(X + u)
        np.testing.assert_allclose(c.g, b.g, rtol=0, atol=32 * EPS * 1e-2)


def dense_surface(name: str, n: int = 200001) -> np.ndarray:
    """(n, 2) [m] own-frame surface points, dense (the whole circle for the cylinder)."""
    if name == "cylinder":
        phi = np.linspace(-math.pi, math.pi, n)
        return np.column_stack((R_CYL * np.sin(phi), -R_CYL + R_CYL * np.cos(phi)))
    return surface_points(name, np.linspace(-8e-3, 8e-3, n))


def brute_distance(X: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, float]:
    """The distance (n,) [m] of each point to the nearest sample of S, and the largest sample
    spacing [m]: the true distance is within spacing / 2 below it."""
    d = np.array([np.sqrt(np.min(((S - x) ** 2).sum(axis=1))) for x in X])
    return d, float(np.max(np.linalg.norm(np.diff(S, axis=0), axis=1)))


@pytest.mark.parametrize("name", SHAPES)
def test_the_closest_point_is_the_nearest_of_a_dense_sampling(name):
    """Global optimality on both sides of the surface: the distance to the closest point is at
    most the distance to every sample, and at least the nearest sample's less half a spacing."""
    ind = make(name)
    X = np.random.default_rng(13).uniform([-3e-3, -1.2e-3], [3e-3, 1.2e-3], (150, 2))
    c = ind.closest(X)
    dist = np.linalg.norm(X - c.point, axis=1)
    brute, spacing = brute_distance(X, dense_surface(name))
    assert np.all(dist <= brute + 16 * EPS * 1e-2)
    assert np.all(dist >= brute - spacing / 2)
    np.testing.assert_allclose(np.abs(c.g), dist, rtol=1e-12, atol=1e-18)
    inside = X[:, 1] < ind.height(X[:, 0])  # the object is below its surface (a graph, or the disc's cap here)
    np.testing.assert_array_equal(c.g < 0, inside)


@pytest.mark.parametrize("name", ["grating", "profile"])
def test_far_points_get_the_right_sign_and_an_upper_bound(name):
    """Beyond the search window, |g| is at least the true distance and at most the vertical one."""
    ind = make(name)
    X = np.array([[0.1e-3, 10e-3], [0.3e-3, -10e-3], [-1.1e-3, 50e-3], [2.6e-3, -4e-3]])
    c = ind.closest(X)
    vertical = X[:, 1] - ind.height(X[:, 0])
    brute, spacing = brute_distance(X, dense_surface(name))
    np.testing.assert_array_equal(np.sign(c.g), np.sign(vertical))
    assert np.all(np.abs(c.g) >= brute - spacing / 2)
    assert np.all(np.abs(c.g) <= np.abs(vertical) + 16 * EPS * 1e-2)


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("side", ["below", "above"])
def test_the_default_position_just_touches_the_skin(name, side):
    # a fingertip-like skin: a circle of radius 8 mm, offset; its lowest (below) or highest (above) point
    th = np.linspace(0.0, 2 * math.pi, 721)[:-1]
    skin = np.column_stack((0.3e-3 + 8e-3 * np.cos(th), 2e-3 + 8e-3 * np.sin(th)))
    ind = make(name, side)
    p = touching_position(ind, skin)
    extreme = skin[np.argmin(skin[:, 1])] if side == "below" else skin[np.argmax(skin[:, 1])]
    assert p[0] == extreme[0]
    c = ind.placed(p).closest(skin)
    assert c.g.min() == pytest.approx(0.0, abs=16 * EPS * 1e-2)
    assert c.g.min() >= -16 * EPS * 1e-2


def test_refusals_of_bad_parameters():
    for make_bad in (lambda: Cylinder(0.0), lambda: Wedge(math.pi, 1e-3), lambda: Wedge(1.0, -1e-3),
                     lambda: Braille(dot_height=1e-3, base_diameter=1e-3),
                     lambda: Braille(fillet_radius=1e-3), lambda: Grating(1e-3, 0.0, 5e-3),
                     lambda: Grating(1e-3, 1e-4, 4e-3), lambda: Profile([0.0, 1e-3, 1e-3], [0.0, 1e-4, 0.0]),
                     lambda: Flat("left")):
        with pytest.raises(ValueError):
            make_bad()
