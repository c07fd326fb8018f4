"""Run your own scenario file through the epoch harness and read the results back.

Run it with::

    python examples/own_scenario_file.py results/my-contact            # 3 epochs
    python examples/own_scenario_file.py results/my-contact --epochs 5 --scenario my-contact \
        --file examples/my_scenarios.yaml

It loads the scenario ``my-contact`` from ``examples/my_scenarios.yaml`` (beside this script: the
structure of the package's ``contact-short`` with a smaller, softer, shifted box and a larger
coupling gain c), runs its epochs with ``coupled_dmp.experiments.registry.run_experiment`` (the
harness with the scenario's own analysis, if it names one) into the folder given on the command
line, then reads that folder back with ``coupled_dmp.station.runs.results.read_results`` and prints,
per epoch, the peak wrist force and the RMS force error. Headless; about 2 s of simulated time
per epoch (a few seconds of wall time each). The folder must not hold an earlier run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.runs.results import read_results
from coupled_dmp.station.scenario import load_scenario

#: The scenario file shipped beside this script.
MY_SCENARIOS = Path(__file__).resolve().with_name("my_scenarios.yaml")


def peak_forces(out_dir: Path, arm: str = "left") -> list[float]:
    """The peak wrist force magnitude (N) of ``arm`` in every saved epoch of ``out_dir``,
    computed from the epoch files' ``<arm>.wrist_force_n`` (world frame, the environment's force
    on the tool, at every controller sample)."""
    _, epochs = read_results(out_dir)
    return [float(np.linalg.norm(arrays[f"{arm}.wrist_force_n"], axis=1).max())
            for arrays in epochs]


def main(argv: list[str] | None = None) -> int:
    """Load the scenario, run the epochs into ``out_dir``, print the per-epoch figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", type=Path, help="result folder (created; must be new)")
    parser.add_argument("--epochs", type=int, default=3, help="number of epochs (default 3)")
    parser.add_argument("--scenario", default="my-contact", help="scenario name in the file")
    parser.add_argument("--file", type=Path, default=MY_SCENARIOS, help="scenario file (YAML)")
    args = parser.parse_args(argv)

    # Checked against the schema and validated here, before anything is built: a misspelt key
    # or a bad value raises an error that names it.
    scenario = load_scenario(args.scenario, filename=args.file)
    box = scenario.boxes["box"]
    coupling = scenario.task.arms["left"].coupling
    print(f"scenario {args.scenario!r} from {args.file}: box {box.size_xyz_m} m, "
          f"modulus {box.hydroelastic_modulus_pa:g} Pa, c = {coupling.c} m/N")

    # The harness plans the task (gain check, reachability), simulates every epoch, updates the
    # ILC memory and saves epoch_NNN.npz, ilc_memory.npz and summary.json after each one.
    run_experiment(scenario, args.epochs, args.out_dir, quiet=True,
                   scenario_name=args.scenario)

    # Everything below comes from the files alone, as a later analysis script would read them.
    summary, _ = read_results(args.out_dir)
    peaks = peak_forces(args.out_dir)
    for record, peak in zip(summary["epochs"], peaks, strict=True):
        print(f"epoch {record['epoch']}: peak force {peak:.2f} N, "
              f"RMS force error {record['rms_force_error_N']:.3f} N, "
              f"{record['sim_time_s']:.2f} s simulated in {record['wall_time_s']:.1f} s")
    print(f"saved in {args.out_dir}: "
          + ", ".join(sorted(path.name for path in args.out_dir.iterdir())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
