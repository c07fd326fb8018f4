"""Meshcat for the station: a loopback-only server, live visualisation, and HTML replays.

``start_meshcat`` opens the browser viewer on ``localhost`` (Drake's own default listens on every
interface), ``add_visualization`` wires the plant's illustration geometry and its hydroelastic
contact forces into it, ``set_scenario_camera`` points Meshcat's camera at the scenario's arms
and objects, and ``start_recording`` / ``export_html`` turn a run into one self-contained HTML
file that replays it offline (it opens on the camera that the live view had).

Typical use::

    meshcat = start_meshcat()
    station = make_station(scenario, meshcat)   # add_visualization(), set_scenario_camera()
    start_recording(meshcat)
    simulator.AdvanceTo(2.0)
    export_html(meshcat, "results/run.html")
"""

from __future__ import annotations

import errno
import itertools
import math
import os
import re
import socket
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, SceneGraph
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmBuses
from pydrake.visualization import ApplyVisualizationConfig, VisualizationConfig

from coupled_dmp.station.scenario import Scenario
from coupled_dmp.station.world.poses import pose_to_rigid_transform

__all__ = [
    "CAMERA_VIEW_DIRECTION",
    "MeshcatPortInUseError",
    "add_visualization",
    "export_html",
    "remote_script_sources",
    "scenario_camera_pose",
    "scenario_view_points",
    "set_scenario_camera",
    "start_meshcat",
    "start_recording",
]

# Drake's own search range when no port is given (see MeshcatParams.port).
DEFAULT_PORT_RANGE: tuple[int, int] = (7000, 7999)

# <script ... src="http://..." or "https://..." or protocol-relative "//...">.
_REMOTE_SCRIPT = re.compile(
    r"""<script\b[^>]*?\bsrc\s*=\s*["']?\s*((?:https?:)?//[^"'\s>]+)""", re.IGNORECASE
)
# ES-module imports of a remote URL inside inline scripts: import ... from "https://...".
_REMOTE_IMPORT = re.compile(
    r"""\bimport\b[^;'"]*?\bfrom\s*["']((?:https?:)?//[^"']+)["']""", re.IGNORECASE
)


#: From the view target towards the camera, in world (unnormalised): from the front (+x), raised
#: about 30 deg and about 20 deg round to the right arm's side (-y), so that neither arm hides the
#: other and a bar held between them is seen from the side, not end-on.
CAMERA_VIEW_DIRECTION: tuple[float, float, float] = (1.0, -0.38, 0.62)
#: The box that an arm works in, as corners in its base frame ``iiwa_link_0`` (x forward, z up;
#: m): 0.6 m forward and 0.75 m up from the base (the links' origins at the scenarios' initial
#: positions lie inside it).
ARM_VIEW_BOX_IN_BASE_M: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.0), (0.6, 0.0, 0.0), (0.0, 0.0, 0.75), (0.6, 0.0, 0.75))
#: Meshcat's default camera: a three.js perspective camera with a 75 deg vertical field of view.
MESHCAT_VERTICAL_FOV_DEG: float = 75.0
#: Room left round the framed points: the camera stands this much farther than the least
#: distance at which a sphere round them fills the field of view.
CAMERA_MARGIN: float = 1.05


class MeshcatPortInUseError(RuntimeError):
    """The port asked of ``start_meshcat`` is already taken (by this process or another)."""


def _port_is_free(host: str, port: int) -> bool:
    """Whether a TCP socket can be bound to ``(host, port)`` right now."""
    bind_host = "" if host == "*" else host
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            probe.bind((bind_host, port))
    except OSError as error:
        # Only "in use" is an answer; any other failure (say, an IPv6 host) tells nothing.
        return error.errno != errno.EADDRINUSE
    return True


def start_meshcat(port: int | None = None, host: str = "localhost") -> Meshcat:
    """Start a Meshcat server that, by default, only this machine can reach.

    Args:
        port: TCP port to listen on. ``None`` lets Drake take the first free port in
            7000-7999; ``0`` asks the OS for an ephemeral one; otherwise 1024-65535.
        host: Interface to listen on. ``"localhost"`` (the default) keeps the viewer on
            loopback; ``"*"`` is Drake's own default of every interface.

    Returns:
        The running server; its ``web_url()`` is the page to open.

    Raises:
        ValueError: ``port`` is outside 0 or 1024-65535.
        MeshcatPortInUseError: ``port`` is already taken.
        RuntimeError: Drake could not open the server for another reason (for ``port=None``:
            every port in 7000-7999 is taken).
    """
    if port is not None and port != 0 and not 1024 <= port <= 65535:
        raise ValueError(f"Meshcat port must be None, 0 or in 1024-65535; got {port}")
    params = MeshcatParams(host=host, port=port)
    try:
        return Meshcat(params)
    except RuntimeError as error:
        if port and not _port_is_free(host, port):
            raise MeshcatPortInUseError(
                f"Meshcat cannot listen on {host}:{port}: the port is already in use "
                f"(perhaps by another Meshcat, in this process or another). Pass port=None to "
                f"let Drake pick a free one in {DEFAULT_PORT_RANGE[0]}-{DEFAULT_PORT_RANGE[1]}, "
                f"or port=0 for an ephemeral one."
            ) from error
        if port is None:
            where = f"any port in {DEFAULT_PORT_RANGE[0]}-{DEFAULT_PORT_RANGE[1]}"
        else:
            where = f"port {port}" if port else "an ephemeral port"
        raise RuntimeError(f"Meshcat could not listen on {host}, {where}: {error}") from error


def add_visualization(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    meshcat: Meshcat,
    config: VisualizationConfig | None = None,
) -> None:
    """Draw ``plant`` in ``meshcat``: illustration geometry and live contact forces.

    Uses Drake's ``ApplyVisualizationConfig``, which adds a ``MeshcatVisualizer`` per geometry
    role (illustration shown; proximity, with its hydroelastic meshes, and inertia hidden until
    toggled in the Meshcat controls) and a ``ContactVisualizer`` that draws point and
    hydroelastic contact forces and moments as they happen. LCM publishing (for Meldis) is
    switched off, so visualising sends nothing onto the network.

    Args:
        builder: The builder holding ``plant`` and ``scene_graph``.
        plant: A finalized plant registered with ``scene_graph``.
        scene_graph: The plant's scene graph.
        meshcat: The server to draw into, e.g. from ``start_meshcat``.
        config: Publish period, colours and which roles to show; Drake's defaults when None.

    Raises:
        ValueError: ``plant`` is not finalized.
    """
    if not plant.is_finalized():
        raise ValueError("add_visualization needs a finalized plant; call plant.Finalize() first")
    ApplyVisualizationConfig(
        config=config if config is not None else VisualizationConfig(),
        builder=builder,
        plant=plant,
        scene_graph=scene_graph,
        meshcat=meshcat,
        # Drake's "null" bus: ApplyVisualizationConfig then adds no LCM publishers at all.
        lcm=DrakeLcm(LcmBuses.kLcmUrlMemqNull),
    )


def _box_corners(X_WB: RigidTransform, size_xyz_m: Iterable[float]) -> list[np.ndarray]:
    """The 8 corners (m, world) of a box of size ``size_xyz_m`` centred on frame B."""
    half = 0.5 * np.asarray(list(size_xyz_m), float)
    return [X_WB @ (half * np.array(signs)) for signs in itertools.product((-1.0, 1.0), repeat=3)]


def scenario_view_points(scenario: Scenario) -> np.ndarray:
    """Points (m, world) that a view of ``scenario`` should hold, one per row (N x 3).

    Per arm, the corners of ``ARM_VIEW_BOX_IN_BASE_M`` in its base pose; the table top's corners;
    each box's corners and each box obstacle's; the two ends of each bar (along its local y) at
    its initial pose; each ball obstacle's centre and its top and bottom.
    """
    points: list[np.ndarray] = []
    for arm in scenario.arms.values():
        X_WBase = pose_to_rigid_transform(arm.base)
        points += [X_WBase @ np.asarray(corner, float) for corner in ARM_VIEW_BOX_IN_BASE_M]
    if scenario.table is not None:
        size = list(scenario.table.size_xyz_m)
        points += _box_corners(pose_to_rigid_transform(scenario.table.top_center), size[:2] + [0.0])
    for box in scenario.boxes.values():
        points += _box_corners(pose_to_rigid_transform(box.pose), box.size_xyz_m)
    for bar in scenario.bars.values():
        X_WBar = pose_to_rigid_transform(bar.pose)
        points += [X_WBar @ np.array([0.0, sign * 0.5 * bar.length_m, 0.0])
                   for sign in (-1.0, 1.0)]
    for obstacle in scenario.obstacles.values():
        centre = np.asarray(obstacle.position_m, float)
        if obstacle.shape == "box":
            points += _box_corners(RigidTransform(centre), obstacle.size_xyz_m)
        else:
            points += [centre + np.array([0.0, 0.0, dz * obstacle.radius_m])
                       for dz in (-1.0, 0.0, 1.0)]
    if not points:
        raise ValueError("the scenario has no arms or objects to point the camera at")
    return np.array(points, float)


def scenario_camera_pose(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Where Meshcat's camera should stand and look to frame ``scenario``'s arms and objects.

    The target T is the centre of the axis-aligned box round ``scenario_view_points``; the camera
    C stands from T along ``CAMERA_VIEW_DIRECTION`` (in front, above, a little to the right
    arm's side), far enough that a sphere round T through the farthest point fits the
    vertical field of view of Meshcat's default camera, with ``CAMERA_MARGIN`` to spare.

    Returns:
        ``(p_WC, p_WT)``: the camera's position and its target's, in m, in Drake's z-up world
        frame (the arguments of ``Meshcat.SetCameraPose``).

    Raises:
        ValueError: the scenario has neither arms nor objects.
    """
    points = scenario_view_points(scenario)
    p_WT = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius_m = max(float(np.linalg.norm(points - p_WT, axis=1).max()), 0.1)
    distance_m = CAMERA_MARGIN * radius_m / math.sin(math.radians(MESHCAT_VERTICAL_FOV_DEG / 2))
    direction = np.asarray(CAMERA_VIEW_DIRECTION, float)
    p_WC = p_WT + distance_m * direction / np.linalg.norm(direction)
    return p_WC, p_WT


def set_scenario_camera(meshcat: Meshcat, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Points ``meshcat``'s camera at ``scenario``'s arms and objects (``scenario_camera_pose``).

    Meshcat keeps the camera pose and target and sends them to every browser that connects
    later and into ``StaticHtml``, so the live view and the replays of ``export_html`` open on
    this camera (until someone moves it in the browser, which does not change what Meshcat
    keeps).

    Returns:
        ``(p_WC, p_WT)``: the camera's position and its target's (m, world).
    """
    p_WC, p_WT = scenario_camera_pose(scenario)
    meshcat.SetCameraPose(camera_in_world=p_WC, target_in_world=p_WT)
    return p_WC, p_WT


def start_recording(meshcat: Meshcat, frames_per_second: float = 64.0) -> None:
    """Record every pose and property Meshcat is sent from now on, for ``export_html``.

    The live view keeps updating while recording.

    Args:
        meshcat: The server whose updates are recorded.
        frames_per_second: Frame rate of the replay.
    """
    if frames_per_second <= 0:
        raise ValueError(f"frames_per_second must be positive; got {frames_per_second}")
    meshcat.StartRecording(
        frames_per_second=frames_per_second, set_visualizations_while_recording=True
    )


def remote_script_sources(html: str) -> list[str]:
    """The remote URLs that ``html`` would load scripts from (``<script src>`` or ``import``).

    Scripts that are inline, or loaded from a relative or ``file:`` address, are not listed.
    """
    return _REMOTE_SCRIPT.findall(html) + _REMOTE_IMPORT.findall(html)


def export_html(meshcat: Meshcat, path: str | os.PathLike[str]) -> Path:
    """Stop recording and write a self-contained HTML replay of it to ``path``.

    Publishes the recording as Meshcat's animation, then saves ``meshcat.StaticHtml()``: the
    viewer's JavaScript, the scene and the animation in one file that opens offline. The file is
    written to a temporary file in the same folder and moved into place, so a reader never sees
    half a file. Without a prior ``start_recording`` it saves the current scene, still.

    Args:
        meshcat: The server that was recording.
        path: Where to write the ``.html`` file; missing parent folders are created.

    Returns:
        The absolute path written.

    Raises:
        RuntimeError: Drake's page would load a script from the network (it should not; the
            file would then not replay offline).
    """
    meshcat.StopRecording()
    meshcat.PublishRecording()
    html = meshcat.StaticHtml()
    remote = remote_script_sources(html)
    if remote:
        raise RuntimeError(f"Meshcat's static HTML would load remote scripts: {remote}")
    target = Path(path).expanduser().resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temp_name = tempfile.mkstemp(
        dir=target.parent, prefix=f".{target.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as temp_file:
            temp_file.write(html)
        os.chmod(temp_name, 0o644)
        os.replace(temp_name, target)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise
    return target
