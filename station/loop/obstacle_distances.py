"""How near each obstacle an arm, its tool and its held bar are, for the obstacle avoidance.

The steering-angle term (``controllers.coupling.ObstacleAvoidance``) decays with distance. Taken
from the tool tip alone, it lets the links, the grip's jaws or a carried bar meet an obstacle
that the tip passes (the bar and a jaw did, in the carries with an obstacle 3 cm nearer). Here
the controller measures, at every controller sample, the distance from each obstacle's centre to
the nearest point of this arm's own geometry, with SceneGraph's signed-distance query
(``QueryObject.ComputeSignedDistanceToPoint``) on a small plant of its own: the arm (links 1-7;
link 0 is fixed to the world), its tool, and the bar it holds, welded to its grip as in the
station. The joints are the measured ones (the controller's held ``position_measured``). The
avoidance's decay takes that distance, so the term grows as any of these parts nears the
obstacle; the tool tip's heading still sets its direction and angle, and the tool's motion is
what it changes.

Why not steer the nearest point itself (its own angle and direction): a flat face heading at the
obstacle (the grip's jaw under the foam ball moved 3 cm nearer) has the obstacle straight ahead,
where the steering angle and the term are zero. Measured: the jaw then hit the ball (-3.3 mm) and
the next epoch stopped at 238 N; with the tip's angle and the nearest distance it passed 3.8 mm
clear (docs/results.md, "Robustness").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydrake.geometry import GeometryId, SceneGraph
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, DiagramBuilder, LeafSystem

from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.world import objects
from coupled_dmp.station.world.station import (
    arm_directives,
    collision_geometry_names,
    model_parser,
    tool_model_name,
)


class ArmGeometry:
    """One arm's links, tool and held bar in a plant of their own, with a SceneGraph to query.

    Args:
        scenario: the scenario (the arm's base, tool and hold; the held bar's size).
        arm_name: the arm (``"left"`` or ``"right"``).
    """

    def __init__(self, scenario: Scenario, arm_name: str) -> None:
        arm = scenario.arms[arm_name]
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        parser = model_parser(plant)
        ProcessModelDirectives(ModelDirectives(directives=arm_directives(arm_name, arm)),
                               plant, parser)
        tool = plant.GetModelInstanceByName(tool_model_name(arm_name))
        held = None
        if arm.hold is not None and arm.hold.object_name in scenario.bars:
            bar = scenario.bars[arm.hold.object_name]
            (held,) = parser.AddModelsFromString(
                objects.bar_sdf(arm.hold.object_name, bar.length_m, bar.radius_m, bar.mass_kg),
                "sdf")
            plant.WeldFrames(plant.GetFrameByName("grip_frame", tool),
                             plant.GetFrameByName(arm.hold.object_frame, held))
        plant.Finalize()
        self.plant: MultibodyPlant = plant
        self.scene_graph: SceneGraph = scene_graph
        self.diagram = builder.Build()
        self.context: Context = self.diagram.CreateDefaultContext()
        self.plant_context: Context = plant.GetMyMutableContextFromRoot(self.context)
        self.scene_graph_context: Context = scene_graph.GetMyContextFromRoot(self.context)
        self.arm_instance = plant.GetModelInstanceByName(arm_name)
        self.geometries: dict[GeometryId, str] = collision_geometry_names(
            plant, scene_graph, [self.arm_instance, tool] + ([held] if held is not None else []),
            skip_bodies=("iiwa_link_0",))

    def _nearest_results(self, q: np.ndarray, centres: np.ndarray) -> list[Any]:
        """Per row of ``centres`` (m, world, (n, 3)), SceneGraph's signed-distance result of the
        arm's geometry nearest it, at joints ``q`` (rad, 7)."""
        self.plant.SetPositions(self.plant_context, self.arm_instance, q)
        query = self.scene_graph.get_query_output_port().Eval(self.scene_graph_context)
        nearest = []
        for centre in centres:
            best, best_result = math.inf, None
            for result in query.ComputeSignedDistanceToPoint(centre, math.inf):
                if result.id_G in self.geometries and result.distance < best:
                    best, best_result = result.distance, result
            nearest.append(best_result)
        return nearest

    def distances(self, q: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """At joints ``q`` (rad, 7), the signed distance (m, (n,); negative inside) from each
        row of ``centres`` (m, world, (n, 3)) to the nearest point of the arm's geometry."""
        return np.array([result.distance for result in self._nearest_results(q, centres)])

    def nearest(self, q: np.ndarray, centres: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """At joints ``q`` (rad, 7), per obstacle centre (m, world, rows of ``centres``):
        ``(distances, points, names)``: the signed distance from the centre to the nearest
        point of the arm's geometry (m, (n,); negative inside it), that point (m, world,
        (n, 3)) and its geometry's name (``<instance>::<body>/<geometry>``)."""
        centres = np.asarray(centres, dtype=float).reshape(-1, 3)
        results = self._nearest_results(q, centres)
        query = self.scene_graph.get_query_output_port().Eval(self.scene_graph_context)
        points = np.array([query.GetPoseInWorld(result.id_G) @ result.p_GN
                           for result in results]).reshape(-1, 3)
        return (np.array([result.distance for result in results]), points,
                [self.geometries[result.id_G] for result in results])


class ObstacleDistances(LeafSystem):
    """Per obstacle, the distance (m) from its centre to this arm's nearest geometry.

    Input ``position_measured`` (7, rad): the arm's joints. Output ``distances`` (n, m): the
    signed distances (``ArmGeometry.distances``), one per obstacle centre in order. Direct
    feedthrough, computed where read (once per controller sample, from the held joints).
    """

    def __init__(self, geometry: ArmGeometry, centres: np.ndarray) -> None:
        super().__init__()
        self._geometry = geometry
        self._centres = np.asarray(centres, dtype=float).reshape(-1, 3)
        self._input = self.DeclareVectorInputPort("position_measured", NUM_ARM_JOINTS)
        self.DeclareVectorOutputPort("distances", len(self._centres), self._calc,
                                     prerequisites_of_calc={self._input.ticket()})

    def _calc(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._geometry.distances(self._input.Eval(context), self._centres))
