"""Geometry: cdd vs the batched enumerators, Minkowski axioms, mixed areas, clipping."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from fistool.errors import PolytopeError
from fistool.geometry import (
    clip_halfplane,
    contains,
    edge_normals,
    hrep_to_vrep,
    minkowski_sum_2d,
    minkowski_sum_3d,
    mixed_area_matrix,
    mixed_volume_tensor,
    order_ccw,
    polygon_area,
    polytope_volume_3d,
    scale_polytope,
    support,
    vertices_2d_batched,
    vertices_3d_batched,
)

rng = np.random.default_rng(7)


@pytest.fixture(autouse=True)
def _fresh_rng() -> None:
    # Each test draws the same numbers whatever ran before it (pytest-xdist spreads tests
    # over workers in no fixed order).
    global rng
    rng = np.random.default_rng(7)


def random_polygon(n: int = 7, center: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    P = rng.normal(size=(n, 2)) + np.asarray(center)
    return order_ccw(P[ConvexHull(P).vertices])


def random_hrep(m: int, d: int) -> tuple[np.ndarray, np.ndarray]:
    A = rng.normal(size=(m, d))
    b = rng.uniform(0.5, 2.0, size=m)  # contains the origin
    box = np.vstack([np.eye(d), -np.eye(d)])  # keep it bounded
    return np.vstack([A, box]), np.concatenate([b, 3 * np.ones(2 * d)])


def same_set(V1: np.ndarray, V2: np.ndarray, tol: float = 1e-7) -> bool:
    if len(V1) != len(V2):
        return False
    d = np.linalg.norm(V1[:, None, :] - V2[None, :, :], axis=-1)
    return bool(np.all(d.min(axis=1) < tol) and np.all(d.min(axis=0) < tol))


@pytest.mark.parametrize(
    ("dims", "enumerate_batch"), [(2, vertices_2d_batched), (3, vertices_3d_batched)]
)
def test_batched_enumeration_matches_cdd(dims: int, enumerate_batch) -> None:  # type: ignore[no-untyped-def]
    hreps = [random_hrep(9 - dims, dims) for _ in range(30)]
    A = np.array([h[0] for h in hreps])
    b = np.array([h[1] for h in hreps])
    for Vb, (Ai, bi) in zip(enumerate_batch(A, b), hreps, strict=True):
        Vc = hrep_to_vrep(Ai, bi)
        assert same_set(Vb, Vc)
        if dims == 2:
            assert polygon_area(Vb) == pytest.approx(polygon_area(Vc))
            assert polygon_area(Vb) > 0  # CCW


def test_h_v_h_round_trip() -> None:
    A, b = random_hrep(9, 2)
    V = hrep_to_vrep(A, b)
    n = edge_normals(V)
    V2 = hrep_to_vrep(n, support(V, n))
    assert same_set(V, V2)


def test_empty_and_lower_dimensional_sets_are_results() -> None:
    # x <= -1 and x >= 1: empty
    A = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    assert len(hrep_to_vrep(A, np.array([-1.0, -1, 1, 1]))) == 0
    assert len(vertices_2d_batched(A[None], np.array([[-1.0, -1, 1, 1]]))[0]) == 0
    # x = 0, |y| <= 1: a segment
    seg = hrep_to_vrep(A, np.array([0.0, 0, 1, 1]))
    assert len(seg) == 2 and polygon_area(seg) == 0
    segb = vertices_2d_batched(A[None], np.array([[0.0, 0, 1, 1]]))[0]
    assert same_set(seg, segb)


def test_unbounded_set_is_a_typed_error() -> None:
    with pytest.raises(PolytopeError, match="unbounded"):
        hrep_to_vrep(np.array([[0.0, -1.0]]), np.array([0.0]))


@pytest.mark.parametrize("k", [2, 3, 5])
def test_minkowski_2d_equals_brute_force_hull(k: int) -> None:
    polys = [random_polygon(rng.integers(3, 9)) for _ in range(k)]
    S = minkowski_sum_2d(polys)
    pts = polys[0]
    for P in polys[1:]:
        pts = (pts[:, None, :] + P[None, :, :]).reshape(-1, 2)
    hull = pts[ConvexHull(pts).vertices]
    assert same_set(S, order_ccw(hull), tol=1e-9)


def test_minkowski_axioms() -> None:
    A, B = random_polygon(6, (1, 2)), random_polygon(8, (-3, 0))
    AB, BA = minkowski_sum_2d([A, B]), minkowski_sum_2d([B, A])
    assert same_set(AB, BA)
    assert polygon_area(AB) >= polygon_area(A) + polygon_area(B)
    for dt in (0.01, 0.3, 2.0):
        assert polygon_area(minkowski_sum_2d([scale_polytope(A, dt), scale_polytope(B, dt)])) == (
            pytest.approx(dt**2 * polygon_area(AB))
        )


def test_minkowski_with_points_and_segments() -> None:
    A = random_polygon()
    p = np.array([[2.0, -1.0]])
    assert same_set(minkowski_sum_2d([A, p]), A + p)
    seg = np.array([[0.0, 0.0], [1.0, 0.0]])
    S = minkowski_sum_2d([A, seg])
    w = A[:, 1].max() - A[:, 1].min()
    assert polygon_area(S) == pytest.approx(polygon_area(A) + w)


def test_mixed_area_quadratic_form_gives_sum_areas() -> None:
    polys = [random_polygon(rng.integers(3, 8), rng.normal(size=2)) for _ in range(4)]
    M = mixed_area_matrix(polys)
    assert np.allclose(M, M.T)
    assert np.allclose(np.diag(M), [polygon_area(P) for P in polys])
    s = rng.uniform(0.1, 2.0, size=4)
    S = minkowski_sum_2d([P * si for P, si in zip(polys, s, strict=True)])
    assert s @ M @ s == pytest.approx(polygon_area(S))


def test_clip_halfplane_and_contains_against_brute_force() -> None:
    P = random_polygon(9)
    a, b = np.array([1.0, 0.3]), 0.1
    C = clip_halfplane(P, a, b)
    X = rng.uniform(-3, 3, size=(4000, 2))
    in_p = contains(P, X)
    in_c = contains(C, X)
    assert np.array_equal(in_c, in_p & (X @ a <= b))
    # contains() agrees with qhull's facet equations
    eq = ConvexHull(P).equations
    assert np.array_equal(in_p, np.all(X @ eq[:, :2].T + eq[:, 2] <= 1e-12, axis=1))


def test_minkowski_3d_volume() -> None:
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    S = minkowski_sum_3d([cube, 2 * cube])
    assert polytope_volume_3d(S) == pytest.approx(27.0)
    assert len(S) == 8


def _box(sides: tuple[float, float, float]) -> np.ndarray:
    return np.array(
        [[x, y, z] for x in (0, sides[0]) for y in (0, sides[1]) for z in (0, sides[2])]
    )


def test_mixed_volumes_of_boxes_follow_the_closed_form() -> None:
    # vol(l1 A + l2 B + l3 C) = prod_k (l1 a_k + l2 b_k + l3 c_k) for axis-aligned boxes, so
    # V(A, B, C) is the permanent of their side lengths over 3!.
    import itertools

    a, b, c = (1.0, 2.0, 3.0), (2.0, 1.0, 1.0), (0.5, 3.0, 2.0)
    M = mixed_volume_tensor([_box(a), _box(b), _box(c)])

    def closed(u, v, w):  # type: ignore[no-untyped-def]
        return sum(u[p[0]] * v[p[1]] * w[p[2]] for p in itertools.permutations(range(3))) / 6

    sides = (a, b, c)
    for i, j, k in itertools.product(range(3), repeat=3):
        assert M[i, j, k] == pytest.approx(closed(sides[i], sides[j], sides[k]), rel=1e-12)
    assert M[0, 0, 0] == pytest.approx(6.0)  # a box's own volume


def test_mixed_volume_cubic_form_gives_sum_volumes() -> None:
    polys = [rng.normal(size=(int(rng.integers(4, 12)), 3)) + rng.normal(size=3) for _ in range(5)]
    M = mixed_volume_tensor(polys)
    for perm in ((1, 0, 2), (0, 2, 1), (2, 1, 0)):
        assert np.allclose(M, M.transpose(perm))
    assert np.allclose(np.diagonal(np.diagonal(M)), [polytope_volume_3d(P) for P in polys])
    for _ in range(5):
        s = rng.uniform(0.0, 2.0, size=5)
        S = minkowski_sum_3d([P * si for P, si in zip(polys, s, strict=True)])
        assert np.einsum("abc,a,b,c", M, s, s, s) == pytest.approx(polytope_volume_3d(S), rel=1e-9)


def test_mixed_volume_of_flat_and_degenerate_sets() -> None:
    # A flat square has no volume but widens a cube it is added to; a segment and a point too.
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    segment = np.array([[0, 0, 0], [0, 0, 2.0]])
    point = np.array([[0.3, 0.2, 0.1]])
    cube = _box((1.0, 1.0, 1.0))
    sets = [square, segment, point, cube]
    M = mixed_volume_tensor(sets)
    assert M[0, 0, 0] == pytest.approx(0.0, abs=1e-12)
    for combo in ([0, 3], [1, 3], [0, 1], [0, 1, 2, 3]):
        s = np.zeros(4)
        s[combo] = 1.0
        explicit = polytope_volume_3d(minkowski_sum_3d([sets[k] for k in combo]))
        assert np.einsum("abc,a,b,c", M, s, s, s) == pytest.approx(explicit, abs=1e-9)
