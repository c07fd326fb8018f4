"""Fit each link's collision primitives in ``models/iiwa14.sdf`` to Drake's collision meshes.

Run: ``python tools/fit_collision_shapes.py`` (after ``pip install -e .``). It reads the mesh
vertex samples of ``tests/data/drake_iiwa14_reference.npz`` (see
``tools/drake_iiwa_reference.py``) and, for every link, keeps the kind (capsule or cylinder)
and the axis direction of each primitive the SDF has now and refits its centre, radius and
length: each vertex goes to the primitive it lies nearest to (or deepest inside), and each
primitive then becomes the smallest that holds ``QUANTILE`` of its vertices to ``TOLERANCE_M``
(the axis through the minimax centre of their projection; a capsule's segment just long enough
that its caps reach them), repeated ``ROUNDS`` times. It prints the poses and sizes to write
into the SDF (radii and lengths rounded up to 1 mm) and the coverage they give; the SDF holds the
values it printed.
"""

from __future__ import annotations

import math

import numpy as np
from mesh_coverage import distance_outside, distance_outside_union
from pydrake.geometry import Capsule, Cylinder, SceneGraph, Shape
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from coupled_dmp import models

REFERENCE = models.MODELS_DIR.parent / "tests" / "data" / "drake_iiwa14_reference.npz"
QUANTILE = 0.997
TOLERANCE_M = 0.003
ROUNDS = 6


def _link_primitives() -> dict[int, list[tuple[str, RigidTransform, Shape]]]:
    """(name, X_BG, shape) of every collision primitive of links 0-7, in the link frames."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models.package_xml_path()))
    (arm,) = parser.AddModels(url=f"package://{models.PACKAGE_NAME}/iiwa14.sdf")
    plant.Finalize()
    inspector = SceneGraph.model_inspector(scene_graph)
    return {link: [(inspector.GetName(geometry).rpartition("::")[2],
                    inspector.GetPoseInFrame(geometry), inspector.GetShape(geometry))
                   for geometry in plant.GetCollisionGeometriesForBody(
                       plant.GetBodyByName(f"iiwa_link_{link}", arm))]
            for link in range(8)}


def _refit(points_G: np.ndarray, kind: type) -> tuple[np.ndarray, float, float, float]:
    """(axis centre in the primitive's x-y, centre z, radius, length) of the smallest
    primitive of ``kind`` along z that holds the points (frame of the old primitive's axes)."""
    planar = points_G[:, :2]
    centre = (planar.min(axis=0) + planar.max(axis=0)) / 2.0
    for _ in range(30):  # towards the minimax centre: step to the farthest point
        farthest = planar[np.argmax(np.linalg.norm(planar - centre, axis=1))]
        centre = centre + 0.05 * (farthest - centre)
    radial = np.linalg.norm(planar - centre, axis=1)
    radius = max(float(np.quantile(radial, QUANTILE)) - TOLERANCE_M, 0.01)
    axial = points_G[:, 2]
    if kind is Capsule:
        reach = np.sqrt(np.maximum((radius + TOLERANCE_M) ** 2 - radial**2, 0.0))
        held = radial <= radius + TOLERANCE_M
        top = float(np.quantile((axial - reach)[held], QUANTILE))
        bottom = float(np.quantile((axial + reach)[held], 1.0 - QUANTILE))
    else:
        top = float(np.quantile(axial, QUANTILE)) - TOLERANCE_M
        bottom = float(np.quantile(axial, 1.0 - QUANTILE)) + TOLERANCE_M
    return centre, (top + bottom) / 2.0, radius, max(top - bottom, 0.005)


def fit_link(vertices: np.ndarray, primitives: list[tuple[str, RigidTransform, Shape]]
             ) -> list[tuple[str, RigidTransform, Shape]]:
    """The refitted primitives of one link (see the module docstring)."""
    for _ in range(ROUNDS):
        nearest = np.argmin([distance_outside(vertices, X, shape) for _, X, shape in primitives],
                            axis=0)
        refitted = []
        for index, (name, X, shape) in enumerate(primitives):
            mine = vertices[nearest == index]
            if len(mine) < 10:
                refitted.append((name, X, shape))
                continue
            rotation = X.rotation()
            centre, z, radius, length = _refit(mine @ rotation.matrix(), type(shape))
            position = rotation.matrix() @ np.array([centre[0], centre[1], z])
            refitted.append((name, RigidTransform(rotation, position),
                             type(shape)(radius, length)))
        primitives = refitted
    return primitives


def main() -> None:
    """Prints the fitted primitives and their coverage, link by link."""
    with np.load(REFERENCE) as stored:
        samples = {link: stored[f"link_{link}_vertices"] for link in range(8)}
    for link, primitives in _link_primitives().items():
        kept = [item for item in primitives if isinstance(item[2], Capsule | Cylinder)]
        fitted = fit_link(samples[link], kept)
        rounded = [(name, X, type(shape)(math.ceil(shape.radius() * 1000 - 1e-6) / 1000,
                                         math.ceil(shape.length() * 1000 - 1e-6) / 1000))
                   for name, X, shape in fitted]
        outside = distance_outside_union(samples[link], [(X, shape) for _, X, shape in rounded])
        print(f"iiwa_link_{link}: {100 * np.mean(outside <= 0.005):.2f} % of "
              f"{len(outside)} vertices within 5 mm, farthest {1000 * outside.max():.1f} mm out")
        for name, X, shape in rounded:
            xyz = " ".join(f"{value:.4f}" for value in X.translation())
            rpy = " ".join(f"{value:.6f}" for value in RollPitchYaw(X.rotation()).vector())
            print(f"  {name}: {type(shape).__name__.lower()} radius {shape.radius():.3f} length "
                  f"{shape.length():.3f}, pose {xyz} {rpy}")


if __name__ == "__main__":
    main()
