"""Pure-numpy polytope geometry: H/V representations, Minkowski sums, areas, support functions."""

from fistool.geometry.hrep import (
    check_vertices,
    hrep_to_vrep,
    normalize_rows,
    vertices_2d_batched,
    vertices_3d_batched,
)
from fistool.geometry.minkowski import (
    clip_halfspace_3d,
    hull_3d,
    minkowski_sum_2d,
    minkowski_sum_3d,
    mixed_area_matrix,
    mixed_volume_tensor,
    polytope_volume_3d,
    scale_polytope,
)
from fistool.geometry.polygon import (
    clip_halfplane,
    contains,
    drop_collinear,
    edge_normals,
    order_ccw,
    polygon_area,
    support,
)

__all__ = [
    "check_vertices",
    "clip_halfplane",
    "clip_halfspace_3d",
    "contains",
    "drop_collinear",
    "edge_normals",
    "hrep_to_vrep",
    "hull_3d",
    "minkowski_sum_2d",
    "minkowski_sum_3d",
    "mixed_area_matrix",
    "mixed_volume_tensor",
    "normalize_rows",
    "order_ccw",
    "polygon_area",
    "polytope_volume_3d",
    "scale_polytope",
    "support",
    "vertices_2d_batched",
    "vertices_3d_batched",
]
