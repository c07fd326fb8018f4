"""Write the reference data the model tests compare our iiwa 14 against, from Drake's own model.

Run: ``python tools/drake_iiwa_reference.py MODELS_GIT_DIR`` (after ``pip install -e .``), with
MODELS_GIT_DIR a clone (or bare git directory) of github.com/RobotLocomotion/models, the
repository Drake loads as ``package://drake_models``. It reads, at that repository's HEAD:

- ``iiwa_description/sdf/iiwa14_no_collision.sdf`` (visual meshes removed, as they are not
  needed): the joint-space mass matrix M(q) (kg m^2, rotor inertia included) of the arm with its
  base welded, at the postures of :data:`POSTURES` (rad);
- ``iiwa_description/meshes/iiwa14/collision/link_<i>.obj``: each link's collision-mesh vertices
  (m, in the link's frame), of which ``SAMPLES_PER_LINK`` are kept, drawn with a fixed seed.

and writes ``tests/data/drake_iiwa14_reference.npz`` (``postures_rad`` (k, 7),
``mass_matrices`` (k, 7, 7), ``link_<i>_vertices`` (n, 3), ``commit`` the repository's commit).
Nothing in the package or the tests reads the repository itself.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

SDF_PATH = "iiwa_description/sdf/iiwa14_no_collision.sdf"
MESH_PATH = "iiwa_description/meshes/iiwa14/collision/link_{}.obj"
OUT = Path(__file__).resolve().parents[1] / "tests" / "data" / "drake_iiwa14_reference.npz"
#: Postures (rad) at which M(q) is compared: zero, the press and lift and carry postures of
#: ``station/scenario/scenarios.yaml``, and two spread over the joint ranges.
POSTURES = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.589504, 1.884419, -1.254781, -1.258742, -0.124381, 0.875947, 2.082376],
    [0.000002, 1.872607, 0.000001, -0.995631, 0.000001, -1.297412, 0.0],
    [0.3, 0.7, -0.4, -1.6, 0.5, 1.1, -0.8],
    [-1.2, -0.5, 1.0, 1.2, -1.5, -0.9, 2.0],
])
SAMPLES_PER_LINK = 2000


def _show(git_dir: str, path: str) -> str:
    return subprocess.run(["git", f"--git-dir={git_dir}", "show", f"HEAD:{path}"], check=True,
                          capture_output=True, text=True).stdout


def mass_matrices(sdf_text: str) -> np.ndarray:
    """M(q) (kg m^2) of the model in ``sdf_text`` at every row of :data:`POSTURES`."""
    text = re.sub(r"<visual\b.*?</visual>", "", sdf_text, flags=re.S)
    plant = MultibodyPlant(time_step=0.0)
    (instance,) = Parser(plant).AddModelsFromString(text, "sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", instance))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    matrices = []
    for q in POSTURES:
        plant.SetPositions(context, q)
        matrices.append(plant.CalcMassMatrix(context))
    return np.array(matrices)


def obj_vertices(obj_text: str) -> np.ndarray:
    """The ``v x y z`` vertices of a Wavefront OBJ text (m), shape (n, 3), duplicates removed."""
    rows = [line.split()[1:4] for line in obj_text.splitlines() if line.startswith("v ")]
    return np.unique(np.array(rows, dtype=float), axis=0)


def main(argv: list[str]) -> None:
    """Reads the repository at ``argv[0]`` and writes :data:`OUT`."""
    if len(argv) != 1:
        raise SystemExit("usage: python tools/drake_iiwa_reference.py MODELS_GIT_DIR")
    git_dir = argv[0]
    commit = subprocess.run(["git", f"--git-dir={git_dir}", "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    arrays: dict[str, np.ndarray] = {"postures_rad": POSTURES,
                                     "mass_matrices": mass_matrices(_show(git_dir, SDF_PATH)),
                                     "commit": np.array(commit)}
    rng = np.random.default_rng(20261215)
    for link in range(8):
        vertices = obj_vertices(_show(git_dir, MESH_PATH.format(link)))
        keep = rng.choice(len(vertices), size=min(SAMPLES_PER_LINK, len(vertices)), replace=False)
        arrays[f"link_{link}_vertices"] = vertices[np.sort(keep)]
        print(f"link {link}: {len(vertices)} vertices, {len(keep)} kept")
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(OUT, **arrays)
    print(f"wrote {OUT} (models commit {commit})")


if __name__ == "__main__":
    main(sys.argv[1:])
