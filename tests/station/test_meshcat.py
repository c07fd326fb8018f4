"""Meshcat: loopback-only server, live visualisation of the station, offline HTML replays.

The browser test drives Debian's headless Chromium through ChromeDriver's W3C WebDriver HTTP
interface (plain urllib, no Selenium), so it can wait until the page's scene really holds both
arms before taking the screenshot. The plain ``chromium --screenshot --virtual-time-budget=N``
command line proved unreliable here: on a page whose replay animation is playing, virtual time
advances only as fast as software rendering, and the same command took 5 s, 10 s or hung past
60 s depending on N; without the budget, the live page races its websocket.

WebGL without a GPU: ``--use-angle=swiftshader --enable-unsafe-swiftshader`` (ANGLE on
SwiftShader, Chromium's CPU renderer). ``--disable-gpu`` alone still renders, through an
automatic software fallback that Chromium logs as deprecated; ``--use-gl=swiftshader`` gives a
blank page.

Where Chromium or ChromeDriver is missing, the browser tests skip, saying why; under CI
(environment variable ``CI`` is ``"true"``, as ``.ci/run`` and CI services set it) they fail
instead, so that a green CI run always means the view really rendered.
"""

from __future__ import annotations

import base64
import errno
import fcntl
import io
import ipaddress
import json
import math
import os
import re
import shutil
import socket
import struct
import subprocess
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest
from PIL import Image
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddRigidHydroelasticProperties,
    Box,
    HalfSpace,
    Meshcat,
    ProximityProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder

from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.station import make_station, set_initial_state
from coupled_dmp.station.world.visualization import (
    MESHCAT_VERTICAL_FOV_DEG,
    MeshcatPortInUseError,
    add_visualization,
    export_html,
    remote_script_sources,
    scenario_camera_pose,
    scenario_view_points,
    set_scenario_camera,
    start_meshcat,
    start_recording,
)

RUN_DURATION_S = 0.25
# The scenario of `coupled-dmp demo`: two arms holding a bar between them, a ball above it.
SCENARIO = "bimanual-carry"
VIEWPORT = (1024, 768)
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    f"--window-size={VIEWPORT[0]},{VIEWPORT[1]}",
    "--hide-scrollbars",
]
BROWSER_TIMEOUT_S = 30.0


# ------------------------------------------------------------------ sockets of this machine

def _decode_proc_address(hex_address: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address:
    """An address as /proc/net/tcp{,6} prints it: 32-bit words in host (little-endian) order."""
    raw = bytes.fromhex(hex_address)
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return ipaddress.ip_address(words)


def _listening_addresses(port: int) -> list[ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """Local addresses of the TCP sockets listening on ``port`` (Linux /proc; else empty)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            address, port_hex = fields[1].split(":")
            if fields[3] == "0A" and int(port_hex, 16) == port:  # 0A: TCP_LISTEN
                found.append(_decode_proc_address(address))
    return found


def _is_loopback(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> bool:
    """Loopback, including IPv4 loopback mapped into IPv6 (``::ffff:127.0.0.1``)."""
    mapped = getattr(address, "ipv4_mapped", None)
    return address.is_loopback or (mapped is not None and mapped.is_loopback)


def _non_loopback_ipv4_addresses() -> list[str]:
    """This machine's own IPv4 interface addresses other than loopback (Linux ioctl; no I/O)."""
    siocgifaddr = 0x8915
    addresses = []
    for _, name in socket.if_nameindex():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                reply = fcntl.ioctl(probe.fileno(), siocgifaddr,
                                    struct.pack("256s", name.encode()[:15]))
            except OSError:
                continue  # no IPv4 address on this interface
        address = socket.inet_ntoa(reply[20:24])
        if not ipaddress.ip_address(address).is_loopback:
            addresses.append(address)
    return addresses


# ------------------------------------------------------------------------------ the runs

def _simulate_station(meshcat: Meshcat) -> None:
    """Builds the carry station drawn in ``meshcat`` and holds it for a short recorded run.

    The camera is whatever ``make_station`` set: the test does not set it.
    """
    scenario = load_scenario(SCENARIO)
    station = make_station(scenario, meshcat)
    simulator = Simulator(station)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    for arm_name, arm in scenario.arms.items():
        station.GetInputPort(f"{arm_name}.position").FixValue(
            context, np.asarray(arm.initial_positions_rad, float))
    set_initial_state(station, context, scenario)
    start_recording(meshcat)
    simulator.Initialize()
    simulator.AdvanceTo(RUN_DURATION_S)


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> tuple[Meshcat, Path]:
    """A Meshcat showing the station after a short recorded run, and its exported replay."""
    meshcat = start_meshcat(port=0)
    _simulate_station(meshcat)
    html_path = export_html(meshcat, tmp_path_factory.mktemp("replay") / "two_arms.html")
    return meshcat, html_path


# ----------------------------------------------------------------------------- the tests

def test_meshcat_listens_on_loopback_only_and_serves_its_page():
    meshcat = start_meshcat()
    url = urlparse(meshcat.web_url())
    assert url.hostname in ("localhost", "127.0.0.1")
    assert url.port == meshcat.port()
    with urllib.request.urlopen(meshcat.web_url(), timeout=10) as response:
        assert response.status == 200
        page = response.read().decode("utf-8", "replace")
    assert "<script" in page and "MeshCat" in page

    # Which addresses the server is bound to, from the kernel's socket table.
    listening = _listening_addresses(meshcat.port())
    if Path("/proc/net/tcp").exists():
        assert listening, "no listening socket found for Meshcat's port"
    assert all(_is_loopback(address) for address in listening), listening
    # Not reachable on this machine's other addresses: binding the same port there succeeds
    # only while nobody listens on it there or on the wildcard address. (A bind sends nothing;
    # this workplace allows test traffic to loopback only, so no connection is tried.)
    for address in _non_loopback_ipv4_addresses():
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            try:
                probe.bind((address, meshcat.port()))
            except OSError as error:
                assert error.errno != errno.EADDRINUSE, f"Meshcat listens on {address}"


def test_a_taken_port_raises_a_clear_error():
    first = start_meshcat(port=0)
    with pytest.raises(MeshcatPortInUseError, match=rf"localhost:{first.port()}.*already in use"):
        start_meshcat(port=first.port())
    with pytest.raises(ValueError, match="got 80"):
        start_meshcat(port=80)


def test_contact_forces_are_drawn_and_nothing_goes_to_lcm():
    """A soft box resting on rigid ground: the hydroelastic contact force appears in Meshcat."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.002, contact_model="hydroelastic_with_fallback"),
        builder)
    friction = CoulombFriction(0.5, 0.5)
    ground = ProximityProperties()
    AddRigidHydroelasticProperties(ground)
    ground.AddProperty("material", "coulomb_friction", friction)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "ground",
                                    ground)
    box = plant.AddRigidBody("box", SpatialInertia.SolidBoxWithMass(1.0, 0.2, 0.2, 0.2))
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(0.05, 1e6, soft)
    soft.AddProperty("material", "coulomb_friction", friction)
    plant.RegisterCollisionGeometry(box, RigidTransform(), Box(0.2, 0.2, 0.2), "box", soft)
    plant.RegisterVisualGeometry(box, RigidTransform(), Box(0.2, 0.2, 0.2), "box",
                                 np.array([0.8, 0.5, 0.2, 1.0]))
    plant.Finalize()
    meshcat = start_meshcat(port=0)
    add_visualization(builder, plant, scene_graph, meshcat)
    diagram = builder.Build()

    kinds = {type(system).__name__ for system in diagram.GetSystems()}
    assert {"MeshcatVisualizer", "ContactVisualizer"} <= kinds
    assert not kinds & {"DrakeVisualizer", "LcmPublisherSystem", "ContactResultsToLcmSystem"}

    simulator = Simulator(diagram)
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                          box, RigidTransform([0.0, 0.0, 0.099]))
    simulator.AdvanceTo(0.1)
    assert meshcat.HasPath("/drake/illustration")
    assert meshcat.HasPath("/drake/contact_forces/hydroelastic")


def test_add_visualization_needs_a_finalized_plant():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
    with pytest.raises(ValueError, match="finalized"):
        add_visualization(builder, plant, scene_graph, start_meshcat(port=0))


def test_a_recorded_run_exports_a_self_contained_html_replay(recorded_run):
    _, html_path = recorded_run
    assert html_path.is_file() and html_path.suffix == ".html"
    assert html_path.stat().st_size > 100_000
    html = html_path.read_text(encoding="utf-8")
    assert not re.search(r"""<script[^>]*\bsrc\s*=\s*["']?\s*(https?:)?//""", html, re.IGNORECASE)
    assert remote_script_sources(html) == []
    assert "embedded-json" in html  # the scene and its animation travel inside the file
    assert [p.name for p in html_path.parent.iterdir()] == [html_path.name]  # no temp files


def test_remote_scripts_are_found():
    html = ('<script src="https://cdn.example.org/three.js"></script><script src="local.js">'
            '</script><script type="module">import {X} from "http://example.org/x.js";</script>')
    assert remote_script_sources(html) == ["https://cdn.example.org/three.js",
                                           "http://example.org/x.js"]


# ------------------------------------------------------------------------------ the camera

def _camera_frame(p_WC: np.ndarray, p_WT: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Unit vectors (world) of the view: forward (to the target), right and up on the screen."""
    forward = (p_WT - p_WC) / np.linalg.norm(p_WT - p_WC)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


@pytest.mark.parametrize("name", [SCENARIO, "bimanual-carry-two-obstacles", "free-air",
                                  "press-box", "bimanual-lift"])
def test_the_camera_frames_every_arm_and_object_of_the_scenario(name):
    scenario = load_scenario(name)
    p_WC, p_WT = scenario_camera_pose(scenario)
    points = scenario_view_points(scenario)
    assert np.all((points.min(axis=0) <= p_WT) & (p_WT <= points.max(axis=0)))
    assert p_WC[0] > points[:, 0].max() + 0.3, "the camera should stand in front (+x)"
    assert p_WC[2] > p_WT[2] + 0.3, "the camera should look down on the station"
    forward, right, up = _camera_frame(p_WC, p_WT)
    azimuth_deg = math.degrees(math.atan2(-forward[1], -forward[0]))
    assert -40.0 < azimuth_deg < -10.0, "the camera should stand a little to the right arm's side"
    # Every point inside the vertical field of view, both ways (so a square page holds it too).
    depth = (points - p_WC) @ forward
    assert np.all(depth > 0.2)
    half_fov = math.radians(MESHCAT_VERTICAL_FOV_DEG / 2)
    for axis in (right, up):
        assert np.all(np.abs(np.arctan2((points - p_WC) @ axis, depth)) < half_fov)
    # Facing the arms, the left arm (+y) is on the right of the picture, well apart.
    bearing = {arm_name: math.degrees(math.atan2((np.asarray(arm.base.xyz_m) - p_WC) @ right,
                                                 (np.asarray(arm.base.xyz_m) - p_WC) @ forward))
               for arm_name, arm in scenario.arms.items()}
    if len(bearing) == 2:
        assert bearing["left"] - bearing["right"] > 15.0, bearing
    if scenario.bars:  # a bar (along y) seen from the side, not end-on
        assert abs(forward[1]) < math.cos(math.radians(60.0))


_MESHCAT_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


def _msgpack_vector(values: np.ndarray) -> bytes:
    """A 3-vector as Meshcat's msgpack encodes it: fixarray of three float64s."""
    return b"\x93" + b"".join(b"\xcb" + struct.pack(">d", value) for value in values)


def _three_js(p_W: np.ndarray) -> np.ndarray:
    """A point of Drake's z-up world in the y-up frame of Meshcat's camera (three.js)."""
    return np.array([p_W[0], p_W[2], -p_W[1]])


def _assert_camera_commands(html: str, p_WC: np.ndarray, p_WT: np.ndarray, label: str) -> None:
    """``html`` (Meshcat's page) sets the camera's position to p_WC and its target to p_WT."""
    commands = [base64.b64decode(data) for data in _MESHCAT_COMMAND.findall(html)]
    positions = [c for c in commands if b"/Cameras/default/rotated/<object>" in c
                 and b"position" in c]
    targets = [c for c in commands if b"set_target" in c]
    assert positions and targets, f"{label}: no camera commands in the page"
    assert _msgpack_vector(_three_js(p_WC)) in positions[-1], f"{label}: camera position"
    assert _msgpack_vector(_three_js(p_WT)) in targets[-1], f"{label}: camera target"


def test_the_station_sets_the_camera_and_the_replay_opens_on_it(recorded_run):
    meshcat, html_path = recorded_run
    p_WC, p_WT = scenario_camera_pose(load_scenario(SCENARIO))
    # What Meshcat keeps (and sends to every browser that connects), and the exported replay.
    _assert_camera_commands(meshcat.StaticHtml(), p_WC, p_WT, "live state")
    _assert_camera_commands(html_path.read_text(encoding="utf-8"), p_WC, p_WT, "replay")


def test_set_scenario_camera_returns_the_pose_it_sets():
    meshcat = start_meshcat(port=0)
    scenario = load_scenario("free-air")
    p_WC, p_WT = set_scenario_camera(meshcat, scenario)
    expected = scenario_camera_pose(scenario)
    # Exact: set_scenario_camera returns what the same function computes from the same input.
    np.testing.assert_array_equal(p_WC, expected[0])
    np.testing.assert_array_equal(p_WT, expected[1])
    _assert_camera_commands(meshcat.StaticHtml(), p_WC, p_WT, "free-air")


# --------------------------------------------------------------------------- the browser

class _WebDriver:
    """A headless Chromium session through a ChromeDriver process on loopback."""

    def __init__(self, chromedriver: str, chromium: str, profile_dir: Path) -> None:
        # ChromeDriver picks a free port, listens on loopback only and prints the port.
        self._log = profile_dir.with_name("chromedriver.log")
        with self._log.open("w") as log:
            self._process = subprocess.Popen(
                [chromedriver, "--port=0", "--log-level=WARNING"],
                stdout=log, stderr=subprocess.STDOUT)
        self._base = ""
        self._session = ""
        try:
            deadline = time.monotonic() + BROWSER_TIMEOUT_S
            while not self._base and time.monotonic() < deadline:
                found = re.search(r"started successfully on port (\d+)", self._log.read_text())
                if found:
                    self._base = f"http://127.0.0.1:{found.group(1)}"
                elif self._process.poll() is not None:
                    break
                else:
                    time.sleep(0.02)
            if not self._base:
                raise RuntimeError(f"chromedriver did not start: {self._log.read_text()}")
            capabilities = {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
                "binary": chromium,
                "args": [*CHROMIUM_FLAGS, f"--user-data-dir={profile_dir}"]}}}
            self._session = self._call("POST", "/session",
                                       {"capabilities": capabilities})["sessionId"]
            self._call("POST", f"/session/{self._session}/goog/cdp/execute", {
                "cmd": "Emulation.setDeviceMetricsOverride",
                "params": {"width": VIEWPORT[0], "height": VIEWPORT[1],
                           "deviceScaleFactor": 1, "mobile": False}})
        except BaseException:
            self.close()
            raise

    def _call(self, method: str, path: str, body: dict | None = None) -> object:
        """One WebDriver command; returns the reply's ``value``."""
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self._base + path, data=data, method=method,
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=BROWSER_TIMEOUT_S) as response:
            return json.loads(response.read())["value"]

    def open(self, url: str) -> None:
        """Navigates to ``url`` and waits for its load event."""
        self._call("POST", f"/session/{self._session}/url", {"url": url})

    def run(self, script: str) -> object:
        """The value that the JavaScript function body ``script`` returns in the page."""
        return self._call("POST", f"/session/{self._session}/execute/sync",
                          {"script": script, "args": []})

    def wait_for(self, script: str, what: str) -> object:
        """Polls ``script`` until it returns a truthy value; fails naming ``what`` on time-out."""
        deadline = time.monotonic() + BROWSER_TIMEOUT_S
        while time.monotonic() < deadline:
            value = self.run(script)
            if value:
                return value
            time.sleep(0.05)
        raise AssertionError(f"timed out waiting for {what}")

    def screenshot(self, path: Path) -> np.ndarray:
        """Saves the viewport as a PNG at ``path`` and returns its RGB pixels (int array)."""
        png = base64.b64decode(self._call("GET", f"/session/{self._session}/screenshot"))
        path.write_bytes(png)
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)

    def close(self) -> None:
        """Ends the browser session and ChromeDriver."""
        if self._session:
            try:
                self._call("DELETE", f"/session/{self._session}")
            except OSError:
                pass
        self._process.terminate()
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()


def _find_browser() -> tuple[str, str]:
    """Paths of Chromium and ChromeDriver on ``PATH``.

    Where either is missing: a skip saying which, or, when the environment variable ``CI`` is
    ``"true"``, a failure, since CI must run the real-browser tests rather than pass without them.
    """
    found = {"chromium": shutil.which("chromium") or shutil.which("chromium-browser"),
             "chromedriver": shutil.which("chromedriver")}
    missing = [name for name, path in found.items() if path is None]
    if missing:
        reason = (f"{' and '.join(missing)} not found on PATH; install Debian's packages: "
                  f"apt-get install chromium chromium-driver")
        if os.environ.get("CI") == "true":
            pytest.fail(f"{reason}. CI=true: the real-browser tests must run in CI, not skip",
                        pytrace=False)
        pytest.skip(reason)
    return found["chromium"], found["chromedriver"]


def _fake_executable(folder: Path, name: str) -> Path:
    """An executable file ``folder/name`` that does nothing, for ``shutil.which`` to find."""
    path = folder / name
    path.write_text("#!/bin/sh\n")
    path.chmod(0o755)
    return path


@pytest.mark.parametrize("ci, outcome", [("true", pytest.fail.Exception),
                                         ("false", pytest.skip.Exception),
                                         (None, pytest.skip.Exception)])
@pytest.mark.parametrize("present", [(), ("chromium",), ("chromedriver",)])
def test_a_missing_browser_fails_under_ci_and_skips_elsewhere(monkeypatch, tmp_path, ci, outcome,
                                                              present):
    for name in present:
        _fake_executable(tmp_path, name)
    monkeypatch.setenv("PATH", str(tmp_path))
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    missing = {"chromium", "chromedriver"} - set(present)
    with pytest.raises(outcome) as raised:
        _find_browser()
    message = str(raised.value)
    assert all(name in message for name in missing) and "apt-get install" in message
    assert ("CI=true" in message) == (ci == "true")


def test_a_browser_on_path_is_found_with_or_without_ci(monkeypatch, tmp_path):
    chromium = _fake_executable(tmp_path, "chromium")
    chromedriver = _fake_executable(tmp_path, "chromedriver")
    monkeypatch.setenv("PATH", str(tmp_path))
    for ci in ("true", "false"):
        monkeypatch.setenv("CI", ci)
        assert _find_browser() == (str(chromium), str(chromedriver))


@pytest.fixture
def browser(tmp_path) -> Iterator[_WebDriver]:
    """A fresh headless Chromium (own profile folder); see ``_find_browser`` where none is."""
    chromium, chromedriver = _find_browser()
    driver = _WebDriver(chromedriver, chromium, tmp_path / "chromium-profile")
    yield driver
    driver.close()


_SCENE_NODE = "viewer.scene_tree.children['drake']?.children['{}']"
_ARMS_LOADED = ("return typeof viewer !== 'undefined' && "
                "['left', 'right'].every(arm => arm in "
                f"({_SCENE_NODE.format('illustration')}?.children ?? {{}}));")
_PROXIMITY_HIDDEN = f"return {_SCENE_NODE.format('proximity')}?.object.visible === false;"


def _kuka_orange(image: np.ndarray) -> np.ndarray:
    """Mask of the joint housings' orange (1.0, 0.42, 0.04 lit and shaded); the scene is grey."""
    red, green, blue = image[..., 0], image[..., 1], image[..., 2]
    return (red > 150) & (red - blue > 110) & (green > 0.3 * red) & (green < 0.8 * red)


def _assert_both_arms_visible(image: np.ndarray, reference: np.ndarray, label: str) -> None:
    """Orange housings in both halves of the view (one arm each) that the armless view lacks."""
    orange = _kuka_orange(image) & ~_kuka_orange(reference)  # the world triad's x axis is orange
    half = image.shape[1] // 2
    counts = int(orange[:, :half].sum()), int(orange[:, half:].sum())
    assert min(counts) > 1000, f"{label}: orange pixels (left, right half) = {counts}"
    changed = np.abs(image - reference).max(axis=2) > 40
    assert changed.mean() > 0.03, f"{label}: only {changed.mean():.2%} of pixels show the arms"


_CAMERA_IN_PAGE = ("return [viewer.camera.position.toArray(), viewer.controls.target.toArray(), "
                   "viewer.camera.fov];")
_ARM_NODES = {"left": ("left", "left_tool"), "right": ("right", "right_tool")}


def _show(browser: _WebDriver, nodes: tuple[str, ...], visible: bool) -> None:
    """Shows or hides ``/drake/illustration/<node>`` in the page and waits for two new frames."""
    browser.run(f"""
        for (const node of {json.dumps(list(nodes))}) {{
            viewer.set_property(['drake', 'illustration', node], 'visible', {json.dumps(visible)});
        }}
        viewer.set_dirty?.();
        window.__drawn = false;
        requestAnimationFrame(() => requestAnimationFrame(() => {{ window.__drawn = true; }}));
    """)
    browser.wait_for("return window.__drawn === true;", "the page to draw")


def _screenshot_without(browser: _WebDriver, nodes: tuple[str, ...], path: Path) -> np.ndarray:
    """A screenshot with ``nodes`` of the illustration hidden (then shown again)."""
    _show(browser, nodes, False)
    try:
        return browser.screenshot(path)
    finally:
        _show(browser, nodes, True)


def _steady_screenshot(browser: _WebDriver, path: Path) -> np.ndarray:
    """A screenshot once two in a row agree (the background, say, can change after loading)."""
    previous = browser.screenshot(path)
    deadline = time.monotonic() + BROWSER_TIMEOUT_S
    while time.monotonic() < deadline:
        time.sleep(0.2)
        image = browser.screenshot(path)
        if _changed(image, previous).mean() < 1e-3:
            return image
        previous = image
    raise AssertionError(f"the page did not settle for {path.name}")


def _changed(image: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Mask of the pixels that differ clearly between two screenshots."""
    return np.abs(image - other).max(axis=2) > 40


def _assert_the_page_frames_the_scenario(browser: _WebDriver, folder: Path, label: str) -> None:
    """The page opened on the scenario's camera and shows both arms apart and the bar across.

    Screenshots of the page as it is and with each arm, both arms and the bar hidden (in the
    page): each arm alone accounts for a similar area (neither hides the other), the left arm
    (+y) to the right of the right one, and the bar spans a good part of the picture's width.
    """
    position, target, fov_deg = browser.run(_CAMERA_IN_PAGE)
    p_WC, p_WT = scenario_camera_pose(load_scenario(SCENARIO))
    np.testing.assert_allclose(position, _three_js(p_WC), atol=1e-9, err_msg=label)
    np.testing.assert_allclose(target, _three_js(p_WT), atol=1e-9, err_msg=label)
    assert fov_deg == MESHCAT_VERTICAL_FOV_DEG, label

    browser.run("viewer.animator?.pause?.();")  # hold one frame of a replay for the comparisons
    full = _steady_screenshot(browser, folder / f"{label}.png")
    without_arms = _screenshot_without(browser, _ARM_NODES["left"] + _ARM_NODES["right"],
                                       folder / f"{label}_without_arms.png")
    _assert_both_arms_visible(full, without_arms, label)
    width = full.shape[1]
    areas, centres = {}, {}
    for arm_name, nodes in _ARM_NODES.items():
        arm = _changed(full, _screenshot_without(browser, nodes,
                                                 folder / f"{label}_without_{arm_name}.png"))
        areas[arm_name] = int(arm.sum())
        centres[arm_name] = float(np.nonzero(arm)[1].mean()) / width if arm.any() else math.nan
    assert min(areas.values()) > 0.02 * full.shape[0] * width, f"{label}: arm areas {areas}"
    assert min(areas.values()) > 0.4 * max(areas.values()), f"{label}: arm areas {areas}"
    assert centres["left"] - centres["right"] > 0.15, f"{label}: arm centres {centres}"
    bar = _changed(full, _screenshot_without(browser, ("bar",),
                                             folder / f"{label}_without_bar.png"))
    columns = np.nonzero(bar.any(axis=0))[0]
    assert bar.sum() > 500 and columns.size > 0.2 * width, (
        f"{label}: the bar covers {int(bar.sum())} pixels in {columns.size} columns")


def test_headless_chromium_opens_live_and_replay_on_the_scenario_camera(recorded_run, browser,
                                                                        tmp_path):
    meshcat, html_path = recorded_run

    browser.open(meshcat.web_url())
    browser.wait_for(_ARMS_LOADED, "the live page to receive both arms")
    assert browser.run(_PROXIMITY_HIDDEN), "collision geometry should start hidden"
    _assert_the_page_frames_the_scenario(browser, tmp_path, "live")

    browser.open(html_path.as_uri())
    browser.wait_for(_ARMS_LOADED, "the replay to build both arms")
    assert browser.run(_PROXIMITY_HIDDEN), "collision geometry should start hidden"
    _assert_the_page_frames_the_scenario(browser, tmp_path, "replay")
