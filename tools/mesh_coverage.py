"""How well a body's collision primitives cover a point cloud (e.g. the vertices of the real
link's collision mesh): the distance of each point outside the union of the primitives.

Used by ``tests/station/test_models.py`` and ``tools/fit_collision_shapes.py``. Distances in m;
points and poses in the body's frame B.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Shape, Sphere
from pydrake.math import RigidTransform


def distance_outside(points_B: np.ndarray, X_BG: RigidTransform, shape: Shape) -> np.ndarray:
    """Signed distance (m) of each point (n, 3, frame B) from the surface of ``shape`` posed at
    ``X_BG``: positive outside, negative inside. Capsules and cylinders lie along their frame's
    z, centred on its origin, as in Drake. Supports Box, Capsule, Cylinder and Sphere."""
    points = np.atleast_2d(np.asarray(points_B, dtype=float))
    local = (points - X_BG.translation()) @ X_BG.rotation().matrix()
    if isinstance(shape, Sphere):
        return np.linalg.norm(local, axis=1) - shape.radius()
    if isinstance(shape, Capsule):
        half = shape.length() / 2.0
        axial = np.clip(local[:, 2], -half, half)
        return np.linalg.norm(local - np.outer(axial, [0.0, 0.0, 1.0]), axis=1) - shape.radius()
    if isinstance(shape, Cylinder):
        radial = np.hypot(local[:, 0], local[:, 1]) - shape.radius()
        axial = np.abs(local[:, 2]) - shape.length() / 2.0
        outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
        return np.where((radial > 0.0) | (axial > 0.0), outside, np.maximum(radial, axial))
    if isinstance(shape, Box):
        excess = np.abs(local) - np.array([shape.width(), shape.depth(), shape.height()]) / 2.0
        return (np.linalg.norm(np.maximum(excess, 0.0), axis=1)
                + np.minimum(excess.max(axis=1), 0.0))
    raise TypeError(f"distance_outside supports Box, Capsule, Cylinder and Sphere, got "
                    f"{type(shape).__name__}")


def distance_outside_union(points_B: np.ndarray,
                           primitives: list[tuple[RigidTransform, Shape]]) -> np.ndarray:
    """Distance (m) of each point (n, 3, frame B) outside the union of ``primitives``
    ((X_BG, shape) pairs); negative inside one of them."""
    if not primitives:
        raise ValueError("distance_outside_union needs at least one primitive")
    return np.min([distance_outside(points_B, X_BG, shape) for X_BG, shape in primitives], axis=0)
