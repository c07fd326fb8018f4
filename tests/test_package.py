"""The installed package: one import name, no clash with a user's own modules, the core free of
Drake, and the layers importing only downwards (experiments -> loop -> world -> core)."""

import ast
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import coupled_dmp

REPOSITORY = Path(__file__).resolve().parents[1]
PACKAGE_ROOT = Path(coupled_dmp.__file__).resolve().parent

#: Layers from the bottom up; a module may import its own layer and those below it. Inside
#: ``station/`` the layers are its sub-packages, read from the folders.
LAYERS = ("models", "core", "systems", "scenario", "world", "loop", "runs", "lcm", "experiments")
STATION_LAYERS = LAYERS[LAYERS.index("scenario"):LAYERS.index("experiments")]


def _layer(module: str) -> str:
    """The layer of ``coupled_dmp.<...>`` module ``module``: its folder."""
    parts = module.split(".")[1:]
    if not parts:
        return "models"  # the top-level package holds only its version
    if parts[0] == "controllers":
        return "systems" if parts[1:2] == ["systems"] else "core"
    if parts[0] == "station":
        if len(parts) == 1:
            return "scenario"  # station/__init__.py, a docstring only
        return parts[1]
    return parts[0]


def _package_modules() -> dict[str, Path]:
    """Every module of the package, by dotted name, from the source folders."""
    modules = {"coupled_dmp": REPOSITORY / "__init__.py"}
    for folder in ("controllers", "station", "experiments", "models"):
        for path in (REPOSITORY / folder).rglob("*.py"):
            relative = path.relative_to(REPOSITORY).with_suffix("")
            parts = [part for part in relative.parts if part != "__init__"]
            modules[".".join(["coupled_dmp", *parts])] = path
    return modules


def _imports(path: Path) -> set[str]:
    """The ``coupled_dmp`` modules a file imports (at any depth of its code)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {name for name in found if name.split(".")[0] == "coupled_dmp"}


def test_no_module_imports_a_layer_above_its_own():
    modules = _package_modules()
    upward = []
    for name, path in modules.items():
        own = LAYERS.index(_layer(name))
        for imported in _imports(path):
            if imported not in modules:
                continue  # a name imported from a module, checked as its module
            if LAYERS.index(_layer(imported)) > own:
                upward.append(f"{name} ({_layer(name)}) imports {imported} ({_layer(imported)})")
    assert not upward, "\n".join(upward)
    # The check sees the layers: each one has modules, and every module is in one of them (a
    # module straight in station/, outside its sub-packages, is in none).
    assert {_layer(name) for name in modules} == set(LAYERS)


def test_station_is_only_its_layer_folders():
    station = REPOSITORY / "station"
    modules = sorted(path.name for path in station.glob("*.py"))
    assert modules == ["__init__.py"], modules
    folders = sorted(path.name for path in station.iterdir()
                     if path.is_dir() and (path / "__init__.py").exists())
    assert tuple(sorted(STATION_LAYERS)) == tuple(folders)


def test_the_package_has_no_import_circle():
    modules = _package_modules()
    graph = {name: {imported for imported in _imports(path)
                    if imported in modules and imported != name}
             for name, path in modules.items()}
    circles = []
    state: dict[str, str] = {}

    def visit(name: str, trail: list[str]) -> None:
        state[name] = "open"
        for imported in sorted(graph[name]):
            if state.get(imported) == "open":
                circles.append(" -> ".join([*trail[trail.index(imported):], imported]))
            elif imported not in state:
                visit(imported, [*trail, imported])
        state[name] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not circles, "\n".join(circles)


def test_the_layer_check_would_see_an_upward_import(tmp_path):
    source = tmp_path / "upward.py"
    source.write_text("def f():\n    from coupled_dmp.experiments.registry import ANALYSES\n")
    assert "coupled_dmp.experiments.registry" in _imports(source)
    assert LAYERS.index(_layer("coupled_dmp.experiments.registry")) > LAYERS.index(
        _layer("coupled_dmp.station.world.station"))


def test_nothing_in_the_package_is_a_script():
    scripts = [str(path) for path in _package_modules().values()
               if "__main__" in path.read_text() and path.name != "cli.py"]
    assert not scripts


def test_the_wheel_holds_only_coupled_dmp(tmp_path):
    # Built from a copy, so that the build's own folders stay out of the checkout.
    source = tmp_path / "source"
    shutil.copytree(REPOSITORY, source, ignore=shutil.ignore_patterns(
        ".git", "build", "dist", "*.egg-info", "results", "__pycache__", ".pytest_cache"))
    completed = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp_path / "wheel"), str(source)],
        capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    (wheel,) = (tmp_path / "wheel").glob("coupled_dmp-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    tops = {name.split("/")[0] for name in names}
    assert tops == {"coupled_dmp", f"coupled_dmp-{coupled_dmp.__version__}.dist-info"}
    for packaged in ("coupled_dmp/models/iiwa14.sdf", "coupled_dmp/models/package.xml",
                     "coupled_dmp/station/scenario/scenarios.yaml",
                     "coupled_dmp/controllers/systems/dmp_system.py",
                     "coupled_dmp/experiments/cli.py"):
        assert packaged in names


def _run_python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    environment = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=cwd, env=environment, timeout=300)


def test_a_users_own_models_and_controllers_do_not_shadow_ours(tmp_path):
    # A diagram script's folder with modules of the user's own under our sub-packages' names.
    (tmp_path / "models.py").write_text("PACKAGE_NAME = 'the user\\'s own'\n")
    (tmp_path / "controllers").mkdir()
    (tmp_path / "controllers" / "__init__.py").write_text("raise ImportError('not ours')\n")
    (tmp_path / "station.py").write_text("raise ImportError('not ours either')\n")
    script = (
        "import sys\n"
        "sys.path.insert(0, '.')\n"
        "import models\n"
        "from coupled_dmp.station.scenario import load_scenario\n"
        "from coupled_dmp.station.world.station import make_station\n"
        "station = make_station(load_scenario('press-box'))\n"
        "print(station.get_name(), models.PACKAGE_NAME)\n"
    )
    completed = _run_python(script, tmp_path)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.split() == ["station", "the", "user's", "own"]


def test_importing_the_core_imports_no_drake(tmp_path):
    completed = _run_python(
        "import sys\n"
        "import coupled_dmp.controllers\n"
        "print(sorted(name for name in sys.modules if name.split('.')[0] == 'pydrake'))\n",
        tmp_path)
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.strip() == "[]"


@pytest.mark.parametrize("top", ["controllers", "station", "experiments", "models"])
def test_no_top_level_module_of_ours_is_importable(tmp_path, top):
    completed = _run_python(f"import {top}", tmp_path)
    assert completed.returncode != 0
    assert f"No module named '{top}'" in completed.stderr
