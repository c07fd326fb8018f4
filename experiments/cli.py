"""The ``coupled-dmp`` command line.

Subcommands (each registered by an ``_add_<name>`` function that sets ``handler``):

- ``figures --out DIR [--json] [--quiet] [--dt DT]``: run the paper's one-DOF experiments and
  write one PNG per figure into DIR; with ``--json`` print one JSON document with their numbers.
- ``stability --c C --k K [--alpha-z A] [--beta-z B] [--tau T] [--c2 C2] [--dt DT] [--json]``:
  poles of the coupled pair for both coupling schemes, after the gain check of the Appendix.

- ``run SCENARIO --epochs N --out DIR [--scenario-file F] [--scenario-text YAML] [--meshcat]
  [--port P] [--replays all|ends|none] [--resume] [--quiet]``: run a named scenario's task for
  N epochs with the epoch harness and the scenario's analysis, saving every epoch into DIR;
  with ``--meshcat`` a live view on localhost (its URL is printed) and offline HTML replays;
  with ``--lcm-url URL`` (or ``--lcm``: the bus the scenario's ``model_drivers`` name in its
  ``lcm_buses``) against a robot over LCM (``coupled_dmp.station.lcm.controller``), stopping
  after ``--max-missed-periods N`` controller periods in a row without a timely command.
- ``sweep SCENARIO --set KEY=V1,V2,... [--set ...] --epochs N --out DIR [--workers K]
  [--scheduler ADDRESS] [--resume]``: the scenario at every point of the product of the axes.
- ``list [--scenario-file F] [--json]``: the named scenarios.
- ``plot DIR``: an experiment's figures from its result folder.
- ``demo [--out DIR] [--epochs N] ...``: the bimanual carry with Meshcat and its figure.
- ``sim-hardware SCENARIO [--lcm-url URL] [--duration S] [--realtime-rate R] [--lock-step]
  [--meshcat]``: the scenario's station as a robot behind the iiwa driver's LCM interface
  (``coupled_dmp.station.lcm.robot``) on ``--lcm-url`` or the scenario's drivers' bus:
  free-running at real time as the real driver is (a status every 5 ms, the newest command
  used), or with ``--lock-step`` waiting for the controller's answer to each status (for
  deterministic tests only); it prints its real-time factor on exit.
- ``record --lcm-url URL --arm ARM --duration S --out demo.csv [--force] [--scenario NAME]
  [--status-timeout S]``: an arm's measured tool pose (forward kinematics of its status's joints
  on the controller plant of the scenario, which must match the robot's mounting; default
  free-air) over LCM as a demonstration CSV (``coupled_dmp.station.lcm.recorder``), e.g. for a
  teach-in on a real iiwa in hand-guiding mode; Ctrl-C ends it early and writes what was
  recorded.

``figures`` and ``stability`` do not import Drake; the numpy core (and, for ``run`` and ``list``,
Drake) is imported only inside the handlers, so ``--help`` is quick. Errors in the arguments (bad
gains, bad scenarios included) go to stderr with exit status 2; a run stopped by a blow-up or
another runtime failure exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

PROGRAM = "coupled-dmp"
EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2


# ---------------------------------------------------------------------- figures
def _add_figures(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "figures",
        help="run the paper's 1-DOF experiments and write one PNG per figure",
        description="Run Figs. 1, 2, 11 and the ILC and cooperative experiments; write "
        "<key>.png for each into --out.",
    )
    parser.add_argument("--out", required=True, help="directory for the PNGs (created if needed)")
    parser.add_argument(
        "--json", action="store_true", help="print the numbers as one JSON document on stdout"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--dt",
        type=float,
        default=None,
        help="controller period (s) of the ILC and cooperative runs (default 0.002; Figs. 1-2 "
        "always run at 1 ms)",
    )
    parser.set_defaults(handler=_run_figures)


def _run_figures(arguments: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from coupled_dmp.experiments import one_dof, one_dof_figures

    out_dir = Path(arguments.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out must be a directory, got the file {str(out_dir)!r}")
    names = list(one_dof.FIGURES)
    with tqdm(
        total=len(names),
        file=sys.stderr,
        disable=arguments.json or arguments.quiet,
        desc=names[0],
        unit="figure",
    ) as bar:

        def advance(name: str) -> None:
            bar.update(1)
            following = names.index(name) + 1
            if following < len(names):
                bar.set_description(names[following])

        results = one_dof.all_figures(series=True, dt=arguments.dt, progress=advance)
    paths = one_dof_figures.draw_all(results, out_dir)
    summary = {
        name: {key: value for key, value in result.items() if key != "series"}
        for name, result in results.items()
    }
    if arguments.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        for name, path in paths.items():
            print(f"{name}: {path}")
            print("  " + _brief(name, summary[name]))
    return EXIT_OK


def _brief(name: str, result: dict[str, Any]) -> str:
    """One line of the headline numbers of an experiment."""
    if name == "fig1":
        return (f"min y {result['min_y_m']:.4f} m, final {result['final_y_m']:.4f} m, "
                f"limit {result['limit_m']} m")
    if name == "fig2":
        return ", ".join(
            f"{scheme}: peak {result[scheme]['peak_force_N']:.3f} N, overshoot "
            f"{result[scheme]['overshoot_N']:.3f} N"
            for scheme in ("velocity", "velocity_acceleration", "acceleration")
        )
    if name == "fig11":
        return (f"max |imag| velocity+acceleration {result['velocity_acceleration_max_imag']:.3g}, "
                f"acceleration only {result['acceleration_max_imag']:.3g} rad/s")
    if name == "ilc_contact":
        peaks = result["peak_force_N"]
        return f"peak force epoch 1 {peaks[0]:.3f} N -> epoch {len(peaks)} {peaks[-1]:.3f} N"
    if name == "ilc_desired_force":
        errors = result["rms_error_N"]
        return (f"RMS force error epoch 1 {errors[0]:.3f} N -> epoch {len(errors)} "
                f"{errors[-1]:.3f} N")
    if name == "cooperative":
        return ", ".join(
            f"{case}: max distance error {result[case]['max_distance_error_m'][0] * 1000:.2f} -> "
            f"{result[case]['max_distance_error_m'][-1] * 1000:.3f} mm"
            for case in ("lf_1_1", "lf_0_1")
        )
    return ""


# ---------------------------------------------------------------------- stability
def _add_stability(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "stability",
        help="poles of the coupled pair (Appendix) for the given gains",
        description="Check the gains (Eq. 15 signs, stability; with --dt the sampled loop) and "
        "print the poles of the velocity+acceleration and of the acceleration-only scheme.",
    )
    parser.add_argument("--alpha-z", type=float, default=48.0, help="DMP gain alpha_z (default 48)")
    parser.add_argument(
        "--beta-z", type=float, default=None, help="DMP gain beta_z (default alpha_z / 4)"
    )
    parser.add_argument("--tau", type=float, default=1.0, help="temporal scaling tau (s)")
    parser.add_argument("--c", type=float, required=True, help="force gain c (m/N)")
    parser.add_argument("--k", type=float, required=True, help="spring stiffness k (N/m)")
    parser.add_argument("--c2", type=float, default=0.0, help="acceleration-level gain c2 (s)")
    parser.add_argument("--dt", type=float, default=None, help="controller period (s)")
    parser.add_argument(
        "--formula",
        choices=("derived", "paper"),
        default="derived",
        help="A matrix: derived from Eqs. (16)-(21) (default) or Eq. (27) as printed",
    )
    parser.add_argument(
        "--single",
        action="store_true",
        help="one DMP against an environment of stiffness k instead of the coupled pair",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    parser.set_defaults(handler=_run_stability)


def _run_stability(arguments: argparse.Namespace) -> int:
    from coupled_dmp.controllers import stability

    beta_z = arguments.alpha_z / 4.0 if arguments.beta_z is None else arguments.beta_z
    coupled_pair = not arguments.single
    gains = (arguments.alpha_z, beta_z, arguments.tau, arguments.c, arguments.k, arguments.c2)
    # The scheme a run would use is checked strictly: bad gains stop here, naming the gain.
    proposed = stability.check_gains(
        *gains, dt=arguments.dt, scheme="velocity_acceleration", formula=arguments.formula,
        coupled_pair=coupled_pair,
    )
    comparison_poles = stability.eigenvalues(
        arguments.alpha_z, beta_z, arguments.tau, arguments.c * arguments.k, arguments.c2,
        scheme="acceleration", coupled_pair=coupled_pair,
    )
    report: dict[str, Any] = {
        "velocity_acceleration": _pairs(proposed.eigenvalues),
        "acceleration": _pairs(comparison_poles),
        "formula": arguments.formula,
        "coupled_pair": coupled_pair,
    }
    stable = bool(comparison_poles.real.max() < 0.0)
    if arguments.dt is not None:
        radius = stability.sampled_spectral_radius(
            arguments.alpha_z, beta_z, arguments.tau, arguments.c * arguments.k, arguments.c2,
            arguments.dt, scheme="acceleration", coupled_pair=coupled_pair,
        )
        stable = stable and radius < 1.0
        report["sampled_spectral_radius"] = {
            "velocity_acceleration": proposed.spectral_radius,
            "acceleration": radius,
        }
        report["velocity_loop_gain"] = proposed.loop_gain
        report["ck_limit"] = proposed.ck_limit
    report["stable"] = stable
    if arguments.json:
        print(json.dumps(report, allow_nan=False))
        return EXIT_OK
    system = "coupled pair (2 c k)" if coupled_pair else "one DMP on a surface (c k)"
    print(f"{system}, c k = {arguments.c * arguments.k:g}, c2 = {arguments.c2:g} s, "
          f"tau = {arguments.tau:g} s, formula {arguments.formula}")
    print(f"  velocity + acceleration poles (1/s): {_describe(proposed.eigenvalues)}")
    print(f"  acceleration only poles (1/s):       {_describe(comparison_poles)}")
    if arguments.dt is not None:
        radii = report["sampled_spectral_radius"]
        print(f"  sampled at dt = {arguments.dt:g} s: spectral radius "
              f"{radii['velocity_acceleration']:.6f} (velocity + acceleration), "
              f"{radii['acceleration']:.6f} (acceleration only); c k must stay below "
              f"{proposed.ck_limit:.4g}")
    print(f"  stable: {'yes' if stable else 'no (acceleration-only comparison scheme)'}")
    return EXIT_OK


def _pairs(poles) -> list[list[float]]:
    return [[float(pole.real), float(pole.imag)] for pole in poles]


def _describe(poles) -> str:
    return ", ".join(f"{pole.real:.6g} {'+' if pole.imag >= 0 else '-'} {abs(pole.imag):.6g}j"
                     for pole in poles)


# ---------------------------------------------------------------------- run
def _add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario-file", default=None,
                        help="YAML file of named scenarios (default: the package's)")
    parser.add_argument("--scenario-text", default=None,
                        help="YAML mapping merged over the scenario, e.g. "
                        "'{controller_rate_hz: 30}'")


def _add_run_arguments(parser: argparse.ArgumentParser, epochs_default: int | None,
                       out_default: str | None) -> None:
    """The arguments ``run`` and ``demo`` share."""
    if epochs_default is None:
        parser.add_argument("--epochs", type=int, required=True, help="total number of epochs")
    else:
        parser.add_argument("--epochs", type=int, default=epochs_default,
                            help=f"total number of epochs (default {epochs_default}, as in the "
                            "paper)")
    if out_default is None:
        parser.add_argument("--out", required=True,
                            help="folder of the results (created if needed)")
    else:
        parser.add_argument("--out", default=out_default,
                            help=f"folder of the results (default {out_default})")
    parser.add_argument("--port", type=int, default=None,
                        help="Meshcat's port (default: the first free one from 7000)")
    parser.add_argument("--replays", choices=("all", "ends", "none"), default="ends",
                        help="with Meshcat, which epochs get an offline HTML replay "
                        "epoch_NNN.html (about 12 MB each): every one, the first and the last "
                        "(default), or none")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run saved in --out after its last complete epoch")
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no epoch lines")


def _add_run(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run",
        help="run a scenario's coupled-DMP task for N epochs, saving every epoch",
        description="Run the named scenario's task (DMPs, couplings, ILC) on the simulated "
        "station epoch after epoch; after each one write epoch_NNN.npz, ilc_memory.npz and "
        "summary.json into --out.",
    )
    parser.add_argument("scenario", help="name of the scenario (see: coupled-dmp list)")
    _add_scenario_arguments(parser)
    parser.add_argument("--meshcat", action="store_true",
                        help="live view in Meshcat (localhost) and offline HTML replays")
    parser.add_argument("--lcm-url", default=None,
                        help="run the controllers against a robot on this LCM bus (coupled-dmp "
                        "sim-hardware in another process, or a real iiwa pair) instead of the "
                        "in-process simulation")
    parser.add_argument("--lcm", action="store_true",
                        help="as --lcm-url, on the bus the scenario's model_drivers name in its "
                        "lcm_buses (else Drake's default bus)")
    parser.add_argument("--max-missed-periods", type=int, default=None, metavar="N",
                        help="with --lcm-url or --lcm: hold the arms and stop (exit 1) after N "
                        "controller periods in a row whose command was skipped or late "
                        "(default 20)")
    _add_driver_argument(parser, "with --lcm-url or --lcm: the robot's channels, as its driver "
                         "runs: ")
    parser.add_argument("--skill", default=None, metavar="FILE",
                        help="start epoch 1 from the coupling a skill (coupled-dmp generalise) "
                        "predicts for this scenario's values of its swept keys")
    _add_run_arguments(parser, epochs_default=None, out_default=None)
    parser.set_defaults(handler=_run_epochs)


def _load_scenario(arguments: argparse.Namespace, name: str) -> Any:
    """The scenario the arguments name, with errors in the command line's words."""
    from coupled_dmp.station.scenario import MalformedYAMLError, load_scenario

    scenario_file = getattr(arguments, "scenario_file", None)
    try:
        return load_scenario(name, filename=scenario_file,
                             overrides_text=getattr(arguments, "scenario_text", None))
    except MalformedYAMLError as error:
        flag = "--scenario-text" if error.source == "overrides text" else "--scenario-file"
        raise ValueError(f"{flag}: {error}") from None
    except FileNotFoundError as error:
        raise ValueError(f"--scenario-file: {error}") from None


def _run_task(arguments: argparse.Namespace, name: str, scenario: Any, meshcat: Any
              ) -> list[dict[str, Any]]:
    """Run ``scenario`` as the arguments say; errors in the command line's words."""
    from pathlib import Path

    from coupled_dmp.experiments.registry import analysis_for
    from coupled_dmp.station.runs.harness import ExistingResultsError, headline, run_epochs
    from coupled_dmp.station.runs.results import FolderInUseError

    if arguments.epochs < 1:
        raise ValueError(f"--epochs must be at least 1, got {arguments.epochs}")
    if Path(arguments.out).exists() and not Path(arguments.out).is_dir():
        raise ValueError(f"--out must be a folder, got the file {arguments.out!r}")
    analysis = analysis_for(scenario)
    start_weights, start_record = _skill_start(arguments, name, scenario)
    try:
        records = run_epochs(scenario, arguments.epochs, arguments.out, meshcat=meshcat,
                             resume=arguments.resume, quiet=arguments.quiet,
                             scenario_name=name, analysis=analysis, replays=arguments.replays,
                             start_weights=start_weights, start_record=start_record)
    except FolderInUseError as error:
        raise ValueError(f"--out: {error}") from None
    except ExistingResultsError as error:
        listed = ", ".join(error.existing[:3]) + (" ..." if len(error.existing) > 3 else "")
        raise ValueError(f"--out {arguments.out!r} already holds results ({listed}): pass "
                         "--resume to continue them, or choose another --out; nothing was "
                         "overwritten") from None
    if not arguments.quiet:
        _print_epochs(records, analysis.headline if analysis is not None else headline)
    return records


def _skill_start(arguments: argparse.Namespace, name: str, scenario: Any
                 ) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """``--skill``'s weights for epoch 1 and its summary record (None, None without it); its
    extrapolation warnings printed as one line each."""
    path = getattr(arguments, "skill", None)
    if path is None:
        return None, None
    import warnings
    from pathlib import Path

    from coupled_dmp.experiments.skills import ExtrapolationWarning, load_skill, skill_start
    from coupled_dmp.station.runs.epochs import resolved_scenario

    skill = load_skill(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ExtrapolationWarning)
        weights, record = skill_start(skill, resolved_scenario(scenario), name,
                                      source=f"--skill {path}")
    for warning in caught:
        print(f"{PROGRAM} run: warning: {warning.message}", file=sys.stderr, flush=True)
    return weights, record | {"file": str(Path(path).resolve())}


def _print_epochs(records: list[dict[str, Any]], show: Any, simulated: bool = True) -> None:
    """One line per epoch record: its headline figures (``show(record)``) and its wall time,
    with the simulated time it took when ``simulated``."""
    for record in records:
        figures = ", ".join(f"{label} {value}" for label, value in show(record).items())
        took = f"{record['wall_time_s']:.0f} s"
        if simulated:
            took += f" for {record['sim_time_s']:.1f} s simulated"
        print(f"epoch {record['epoch']}: {figures} ({took})")


def _start_meshcat(arguments: argparse.Namespace) -> Any:
    from coupled_dmp.station.world.visualization import start_meshcat

    meshcat = start_meshcat(arguments.port)
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def _report_files(arguments: argparse.Namespace, records: list[dict[str, Any]]) -> None:
    from pathlib import Path

    replays = sorted(Path(arguments.out).glob("epoch_*.html"))
    print(f"results: {arguments.out} ({len(records)} epochs; summary.json, ilc_memory.npz, "
          "epoch_NNN.npz)")
    if replays:
        print("replays (open in a browser, offline): "
              + ", ".join(str(path) for path in replays))


def _add_driver_argument(parser: argparse.ArgumentParser, lead: str) -> None:
    from coupled_dmp.station.lcm.channels import DRIVERS

    # No default here, so that a --driver given without an LCM run can be refused (_driver).
    parser.add_argument("--driver", choices=DRIVERS, default=None,
                        help=lead + "'per-arm' (default), one drake-iiwa-driver per arm on "
                        "IIWA_COMMAND_<ARM> / IIWA_STATUS_<ARM>; 'shared', one driver for all "
                        "arms (kuka_driver --num_robots 2) on IIWA_COMMAND / IIWA_STATUS of 14 "
                        "joints, the scenario's first arm at joints 1-7, so that both arms take "
                        "each command together")


def _driver(arguments: argparse.Namespace) -> str:
    """``--driver``, or the default layout (one driver per arm) when it was not given."""
    from coupled_dmp.station.lcm.channels import DEFAULT_DRIVER

    return arguments.driver or DEFAULT_DRIVER


def _run_over_lcm(arguments: argparse.Namespace) -> int:
    """``run --lcm-url`` / ``run --lcm``: the epochs against a robot over LCM."""
    if arguments.lcm and arguments.lcm_url is not None:
        raise ValueError("give --lcm-url or --lcm, not both")
    if arguments.lcm_url is not None:
        _check_lcm_url(arguments.lcm_url)
    for flag, given in (("--meshcat", arguments.meshcat), ("--resume", arguments.resume)):
        if given:
            raise ValueError(f"{flag} does not go with --lcm-url or --lcm")
    if arguments.epochs < 1:
        raise ValueError(f"--epochs must be at least 1, got {arguments.epochs}")
    import warnings

    from coupled_dmp.experiments.registry import analysis_for
    from coupled_dmp.station.lcm.controller import (
        MAX_MISSED_PERIODS,
        ControllerTimingWarning,
        check_max_missed_periods,
        run_lcm_epochs,
    )
    from coupled_dmp.station.runs.epochs import headline

    missed = MAX_MISSED_PERIODS if arguments.max_missed_periods is None else (
        check_max_missed_periods(arguments.max_missed_periods, "--max-missed-periods"))
    scenario = _load_scenario(arguments, arguments.scenario)
    analysis = analysis_for(scenario)
    lcm_url = _lcm_url(arguments, scenario)
    start_weights, start_record = _skill_start(arguments, arguments.scenario, scenario)
    default_show = warnings.showwarning

    def show_warning(message: Any, category: Any, *where: Any, **more: Any) -> None:
        # The controller's timing warnings as one line each, without the source line.
        if issubclass(category, ControllerTimingWarning):
            print(f"{PROGRAM} run: warning: {message}", file=sys.stderr, flush=True)
        else:
            default_show(message, category, *where, **more)

    with warnings.catch_warnings():
        warnings.simplefilter("always", ControllerTimingWarning)
        warnings.showwarning = show_warning
        records = run_lcm_epochs(scenario, arguments.epochs, arguments.out, lcm_url,
                                 scenario_name=arguments.scenario, quiet=arguments.quiet,
                                 max_missed_periods=missed, start_weights=start_weights,
                                 start_record=start_record,
                                 driver=_driver(arguments), analysis=analysis)

    def show(record: dict[str, Any]) -> dict[str, str]:
        figures = analysis.headline(record) if analysis is not None else headline(record)
        return {**figures,
                "latency p99": f"{record['latency_p99_ms']:.2f} ms",
                "late": f"{record['late_ticks']}/{record['ticks']}",
                "skipped": str(record["skipped_ticks"])}

    if not arguments.quiet:
        _print_epochs(records, show, simulated=False)
    print(f"results: {arguments.out} ({len(records)} epochs over {lcm_url}; "
          "summary.json, ilc_memory.npz, epoch_NNN.npz)")
    return EXIT_OK


def _run_epochs(arguments: argparse.Namespace) -> int:
    if arguments.lcm_url is not None or arguments.lcm:
        return _run_over_lcm(arguments)
    if arguments.port is not None and not arguments.meshcat:
        raise ValueError("--port needs --meshcat")
    for flag, given in (("--max-missed-periods", arguments.max_missed_periods),
                        ("--driver", arguments.driver)):
        if given is not None:
            raise ValueError(f"{flag} goes with --lcm-url or --lcm")
    scenario = _load_scenario(arguments, arguments.scenario)
    meshcat = _start_meshcat(arguments) if arguments.meshcat else None
    records = _run_task(arguments, arguments.scenario, scenario, meshcat)
    _report_files(arguments, records)
    return EXIT_OK


# ---------------------------------------------------------------------- sweep
def _add_sweep(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sweep", help="run a scenario at every point of a product of overrides, in parallel",
        description="Run the named scenario at every point of the product of the --set axes "
        "(dotted scenario keys), each into OUT/point_NNN, on a local process pool (one "
        "simulation per core) or a Dask cluster; write OUT/sweep.csv, OUT/sweep.json (one row "
        "per point: overrides, headline figures of the first and last epoch, target met, wall "
        "time) and OUT/sweep.png.")
    parser.add_argument("scenario", help="name of the scenario (see: coupled-dmp list)")
    parser.add_argument("--set", dest="axes", action="append", required=True,
                        metavar="KEY=V1,V2,...",
                        help="a swept scenario key and its values (YAML), e.g. "
                        "task.arms.left.coupling.c=0.2,0.5; repeat for a product")
    parser.add_argument("--epochs", type=int, required=True, help="epochs of every point")
    parser.add_argument("--out", required=True, help="folder of the sweep (created if needed)")
    parser.add_argument("--workers", type=int, default=None,
                        help="points run at once on this machine (default: one per core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the points on the Dask scheduler at ADDRESS (tcp://host:port; "
                        "pip install \"coupled-dmp[cluster]\")")
    parser.add_argument("--resume", action="store_true",
                        help="continue the sweep saved in --out, skipping complete points")
    _add_scenario_arguments(parser)
    parser.add_argument("--quiet", action="store_true", help="no line per finished point")
    parser.set_defaults(handler=_run_sweep)


def _run_sweep(arguments: argparse.Namespace) -> int:
    from coupled_dmp.experiments import sweep
    from coupled_dmp.station.runs.results import FolderInUseError

    axes = [sweep.parse_axis(text) for text in arguments.axes]
    _load_scenario(arguments, arguments.scenario)  # the base scenario, errors in our words

    def report(row: dict[str, Any]) -> None:
        if not arguments.quiet:
            settings = ", ".join(f"{key}={value}" for key, value in row["overrides"].items())
            verdict = {True: "target met", False: "target not met", None: ""}[row["target_met"]]
            print(f"{row['folder']} ({settings}): {row['status']}"
                  f"{', ' + verdict if verdict else ''}, {row['wall_time_s']:.0f} s", flush=True)

    try:
        rows = sweep.run_sweep(arguments.scenario, axes, arguments.epochs, arguments.out,
                               workers=arguments.workers, scheduler=arguments.scheduler,
                               resume=arguments.resume, scenario_file=arguments.scenario_file,
                               base_text=arguments.scenario_text, progress=report)
    except FolderInUseError as error:
        raise ValueError(f"--out: {error}") from None
    met = sum(1 for row in rows if row["target_met"])
    print(f"sweep: {arguments.out} ({len(rows)} points, target met at {met}; "
          f"{sweep.SWEEP_CSV}, {sweep.SWEEP_JSON}, {sweep.SWEEP_PLOT})")
    return EXIT_OK


# ---------------------------------------------------------------------- generalise
def _add_generalise(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "generalise",
        help="build a skill from a sweep: the learned coupling as a function of the swept keys",
        description="Fit the final ILC weights of a sweep's complete points as a function of "
        "the swept keys' values (thin-plate-spline RBF with a linear trend), print its "
        "leave-one-out error at every point, and write the skill file that run --skill uses.",
    )
    parser.add_argument("sweep", help="the sweep's folder (holds sweep.json)")
    parser.add_argument("--out", required=True, help="the skill file to write (JSON)")
    parser.add_argument("--smoothing", type=float, default=0.0,
                        help="smoothing of the RBF fit (>= 0; 0: through every point)")
    parser.set_defaults(handler=_run_generalise)


def _run_generalise(arguments: argparse.Namespace) -> int:
    from pathlib import Path

    from coupled_dmp.experiments.skills import build_skill, describe, save_skill

    out = Path(arguments.out)
    if out.exists() and out.is_dir():
        raise ValueError(f"--out must be a file, got the folder {arguments.out!r}")
    skill = build_skill(arguments.sweep, smoothing=arguments.smoothing)
    for line in describe(skill):
        print(line)
    save_skill(skill, out)
    print(f"skill: {out}")
    return EXIT_OK


# ---------------------------------------------------------------------- list
def _add_list(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "list", help="the named scenarios, one line each",
        description="Print every named scenario with its one-line description.")
    parser.add_argument("--scenario-file", default=None,
                        help="YAML file of named scenarios (default: the package's)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON list of {name, kind, analysis, description}")
    parser.set_defaults(handler=_list_scenarios)


def _list_scenarios(arguments: argparse.Namespace) -> int:
    from coupled_dmp.station.scenario import MalformedYAMLError, scenario_names

    try:
        names = scenario_names(arguments.scenario_file)
    except MalformedYAMLError as error:
        raise ValueError(f"--scenario-file: {error}") from None
    except FileNotFoundError as error:
        raise ValueError(f"--scenario-file: {error}") from None
    entries = []
    for name in names:
        scenario = _load_scenario(arguments, name)
        entries.append({"name": name, "kind": "task" if scenario.task.arms else "station",
                        "analysis": scenario.task.analysis or None,
                        "description": scenario.description})
    if arguments.json:
        print(json.dumps(entries))
        return EXIT_OK
    width = max((len(entry["name"]) for entry in entries), default=0)
    for entry in entries:
        print(f"{entry['name']:{width}s}  [{entry['kind']}] "
              f"{entry['description'] or '(no description)'}")
    return EXIT_OK


# ---------------------------------------------------------------------- plot
def _add_plot(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "plot", help="draw an experiment's figures from a result folder",
        description="Draw the paper-like figures of a result folder written by 'coupled-dmp "
        "run' (its summary.json and epoch_NNN.npz alone), by the analysis its scenario names "
        "(task.analysis), into the same folder.")
    parser.add_argument("results", help="the result folder (holds summary.json)")
    parser.set_defaults(handler=_plot_results)


def _plot_results(arguments: argparse.Namespace) -> int:
    from coupled_dmp.experiments.registry import draw_figures

    try:
        paths = draw_figures(arguments.results)
    except FileNotFoundError as error:
        raise ValueError(str(error)) from error
    for path in paths:
        print(path)
    return EXIT_OK


# ---------------------------------------------------------------------- demo
#: The scenario ``demo`` runs: the bimanual carry around an obstacle (Sec. IV-C, Fig. 8).
DEMO_SCENARIO = "bimanual-carry"


def _add_demo(subparsers: argparse._SubParsersAction) -> None:
    from coupled_dmp.experiments.targets import EPOCHS

    parser = subparsers.add_parser(
        "demo", help="two arms carry a bar around an obstacle and learn to (Meshcat, figures)",
        description=f"Run {DEMO_SCENARIO} (Sec. IV-C: the left arm leads the bar around a ball, "
        "the right one follows the force it measures along the bar and learns it by ILC) with "
        "a live Meshcat view on localhost (its URL is printed); leave summary.json, "
        "epoch_NNN.npz, offline replays of the first and last epoch and the paper-like figure "
        f"{DEMO_SCENARIO}.png in --out.")
    _add_run_arguments(parser, epochs_default=EPOCHS[DEMO_SCENARIO], out_default="results/demo")
    # For the tests: a YAML mapping merged over the scenario (a shorter motion).
    parser.add_argument("--scenario-text", default=None, help=argparse.SUPPRESS)
    parser.set_defaults(handler=_run_demo)


def _run_demo(arguments: argparse.Namespace) -> int:
    from coupled_dmp.experiments.registry import draw_figures

    scenario = _load_scenario(arguments, DEMO_SCENARIO)
    records = _run_task(arguments, DEMO_SCENARIO, scenario, _start_meshcat(arguments))
    for path in draw_figures(arguments.out):
        print(f"figure: {path}")
    _report_files(arguments, records)
    return EXIT_OK


# ---------------------------------------------------------------------- sim-hardware
def _check_lcm_url(url: str) -> None:
    """``ValueError`` naming ``--lcm-url`` unless ``url`` has a scheme of ``LCM_SCHEMES``."""
    from coupled_dmp.station.scenario import LCM_SCHEMES

    if not url.startswith(LCM_SCHEMES):
        raise ValueError(f"--lcm-url must start with one of {list(LCM_SCHEMES)}, got {url!r}")


def _lcm_url(arguments: argparse.Namespace, scenario: Any) -> str:
    """``--lcm-url`` if given (its callers check it with :func:`_check_lcm_url` before loading
    the scenario), else the URL of the bus the scenario's drivers name."""
    if arguments.lcm_url is not None:
        return arguments.lcm_url
    from coupled_dmp.station.scenario.drivers import scenario_lcm_url

    return scenario_lcm_url(scenario)


def _add_sim_hardware(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sim-hardware",
        help="run a scenario's station as a robot behind the iiwa driver's LCM interface",
        description="Simulate the scenario's station behind the iiwa driver's LCM interface: "
        "per arm IIWA_COMMAND_<ARM> in, IIWA_STATUS_<ARM> and WRIST_FT_<ARM> "
        "(lcmt_force_torque, tool frame) out every 5 ms (--driver shared: IIWA_COMMAND and "
        "IIWA_STATUS for all arms); a message on COUPLED_DMP_RESET puts "
        "the free objects back (--reset station: the whole station). Free-running by "
        "default, as the real driver is: the plant advances at the wall clock's pace whether "
        "or not a controller answers, and each plant "
        "step uses the newest command received (the last one held; until the first, the arm "
        "holds where it started); a machine too slow for real time runs as fast as it can. "
        "Runs until --duration or Ctrl-C, then prints its real-time factor.",
    )
    parser.add_argument("scenario", help="name of the scenario (see: coupled-dmp list)")
    _add_scenario_arguments(parser)
    parser.add_argument("--lcm-url", default=None,
                        help="LCM bus, e.g. 'udpm://239.255.76.67:7667?ttl=0' (default: the "
                        "scenario's lcm_buses entry its model_drivers name, else Drake's "
                        "default bus)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds to run (default: until interrupted)")
    parser.add_argument("--realtime-rate", type=float, default=1.0,
                        help="pace of the simulation against the wall clock (default 1; 0: as "
                        "fast as it goes)")
    parser.add_argument("--lock-step", action="store_true",
                        help="wait (up to 0.25 s) for the controller's answer to each status "
                        "before simulating on: for deterministic tests, not how a robot behaves "
                        "(a real driver never waits)")
    parser.add_argument("--reset", choices=("objects", "station"), default="objects",
                        help="what a reset message puts back: 'objects' (default), the free "
                        "objects, the arms left as the controller brought them back, as on a "
                        "real robot; 'station', the whole station at the scenario's start (arms "
                        "within 0.1 rad of their initial joints moved there, servo integrals "
                        "zeroed, a held bar re-seated), as the in-process harness starts an epoch")
    _add_driver_argument(parser, "the channels, as a real robot's driver runs them: ")
    parser.add_argument("--meshcat", action="store_true", help="live view in Meshcat")
    parser.add_argument("--port", type=int, default=None,
                        help="Meshcat's port (default: the first free one from 7000)")
    # Fault injection for the tests: the wrist readings stop S simulated seconds after the first
    # command (the statuses go on).
    parser.add_argument("--wrench-stops-after", type=float, default=None, metavar="S",
                        help=argparse.SUPPRESS)
    parser.set_defaults(handler=_run_sim_hardware)


def _run_sim_hardware(arguments: argparse.Namespace) -> int:
    import math
    import signal

    if arguments.lcm_url is not None:
        _check_lcm_url(arguments.lcm_url)
    if arguments.duration is not None and not (math.isfinite(arguments.duration)
                                               and arguments.duration > 0.0):
        raise ValueError(f"--duration must be a number > 0 (s), got {arguments.duration}")
    if not (math.isfinite(arguments.realtime_rate) and arguments.realtime_rate >= 0.0):
        raise ValueError(f"--realtime-rate must be a number >= 0, got {arguments.realtime_rate}")
    if arguments.port is not None and not arguments.meshcat:
        raise ValueError("--port needs --meshcat")
    stops = arguments.wrench_stops_after
    if stops is not None and not (math.isfinite(stops) and stops >= 0.0):
        raise ValueError(f"--wrench-stops-after must be a number >= 0 (s), got {stops}")
    scenario = _load_scenario(arguments, arguments.scenario)
    if not scenario.arms:
        raise ValueError(f"scenario {arguments.scenario!r} has no arms to drive")
    lcm_url = _lcm_url(arguments, scenario)
    from coupled_dmp.station.lcm.robot import RESET_CHANNEL, DriverLayout, run_sim_hardware

    driver = _driver(arguments)
    layout = DriverLayout(tuple(scenario.arms), driver)
    meshcat = _start_meshcat(arguments) if arguments.meshcat else None
    print(f"driver: {layout.describe()}", flush=True)
    for arm_name in scenario.arms:
        joints = layout.joint_slice(arm_name)
        part = f" (joints {joints.start + 1}-{joints.stop})" if layout.shared else ""
        print(f"{arm_name}: command {layout.command_channel(arm_name)}, status "
              f"{layout.status_channel(arm_name)}{part}, wrench "
              f"{layout.wrench_channel(arm_name)}", flush=True)
    print(f"reset: {RESET_CHANNEL}; bus {lcm_url}", flush=True)
    mode = ("lock-step: waits for the controller's answer to each status (for deterministic "
            "tests)" if arguments.lock_step else
            "free-running: does not wait for commands, uses the newest")
    print(f"mode: {mode}", flush=True)
    print("on a reset message: " + ("the whole station back at the scenario's start"
                                    if arguments.reset == "station" else
                                    "the free objects back"), flush=True)
    duration = math.inf if arguments.duration is None else arguments.duration

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    # A termination request ends the run as Ctrl-C does, so that its figures are printed.
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        robot = run_sim_hardware(scenario, lcm_url, duration, arguments.realtime_rate,
                                 meshcat, lock_step=arguments.lock_step,
                                 wrench_stops_after_s=stops, reset=arguments.reset,
                                 driver=driver)
    except KeyboardInterrupt:  # before the simulation started
        print("stopped", flush=True)
        return EXIT_OK
    finally:
        signal.signal(signal.SIGTERM, previous)
    if robot.interrupted:
        print("stopped", flush=True)
    print(f"ran {robot.sim_time_s:g} s simulated; {robot.resets} reset(s)", flush=True)
    target = "as fast as it goes" if arguments.realtime_rate == 0.0 else (
        f"target {arguments.realtime_rate:g}")
    print(f"real-time factor {robot.realtime_factor:.3f} ({robot.sim_time_s:.3f} s simulated in "
          f"{robot.wall_time_s:.3f} s of wall time; {target})", flush=True)
    return EXIT_OK


# ---------------------------------------------------------------------- record
#: The scenario ``record`` takes the arm's base pose and tool from by default.
RECORD_SCENARIO = "free-air"


def _add_record(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "record",
        help="record an arm's measured tool pose over LCM as a demonstration CSV (teach-in)",
        description="Listen to IIWA_STATUS_<ARM> on --lcm-url (a real iiwa behind "
        "drake-iiwa-driver, e.g. in hand-guiding mode, or coupled-dmp sim-hardware) and write "
        "the tool_tip pose of every status, the forward kinematics of its measured joints, as "
        "a demonstration CSV (t,x,y,z,qw,qx,qy,qz; s, m, unit quaternions; world frame) for "
        "--duration seconds of the robot's clock. Statuses stamped utime <= 0 (the driver's "
        "clock not yet synced) are waited out. Nothing is commanded. Ctrl-C ends the "
        "recording early and writes what was recorded.",
    )
    parser.add_argument("--lcm-url", required=True,
                        help="LCM bus of the robot, e.g. 'udpm://239.255.76.67:7667?ttl=0'")
    parser.add_argument("--arm", required=True,
                        help="the arm (an arm of --scenario, e.g. left): its channel is "
                        "IIWA_STATUS_<ARM> (--driver shared: its joints in IIWA_STATUS)")
    parser.add_argument("--duration", type=float, required=True, metavar="S",
                        help="seconds to record (of the statuses' clock)")
    parser.add_argument("--out", required=True,
                        help="the demonstration CSV to write (.csv; its folder must exist)")
    parser.add_argument("--force", action="store_true", help="replace an existing --out")
    parser.add_argument("--scenario", default=RECORD_SCENARIO,
                        help="the scenario whose arm base pose and tool define the world frame "
                        "and the tool_tip frame of the poses: it must match the robot's "
                        f"mounting (default {RECORD_SCENARIO})")
    _add_scenario_arguments(parser)
    parser.add_argument("--status-timeout", type=float, default=10.0, metavar="S",
                        help="how long to wait for the first status (s; default 10)")
    _add_driver_argument(parser, "the robot's channels, as its driver runs: ")
    parser.add_argument("--quiet", action="store_true", help="no lines on stderr")
    parser.set_defaults(handler=_run_record)


def _run_record(arguments: argparse.Namespace) -> int:
    import math
    import signal
    import threading

    for option, value in (("--duration", arguments.duration),
                          ("--status-timeout", arguments.status_timeout)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{option} must be a number > 0 (s), got {value}")
    _check_lcm_url(arguments.lcm_url)
    from coupled_dmp.station.lcm.recorder import (
        SHORTEST_DURATION_S,
        check_out_path,
        record_demonstration,
    )

    if arguments.duration < SHORTEST_DURATION_S:
        raise ValueError(f"--duration must be at least {SHORTEST_DURATION_S:g} s (4 statuses), "
                         f"got {arguments.duration}")

    out = check_out_path(arguments.out, arguments.force, "--out")
    scenario = _load_scenario(arguments, arguments.scenario)
    if arguments.arm not in scenario.arms:
        raise ValueError(f"--arm {arguments.arm!r} is not an arm of scenario "
                         f"{arguments.scenario!r} (its arms: {', '.join(scenario.arms) or 'none'})")
    stop = threading.Event()

    def interrupt(signum: int, frame: Any) -> None:
        stop.set()

    # Ctrl-C and a termination request end the recording early; what was recorded is written.
    previous = {number: signal.signal(number, interrupt)
                for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        summary = record_demonstration(
            scenario, arguments.arm, arguments.lcm_url, arguments.duration, out,
            scenario_name=arguments.scenario, overwrite=arguments.force,
            status_timeout_s=arguments.status_timeout, should_stop=stop.is_set,
            quiet=arguments.quiet, driver=_driver(arguments))
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
    print(f"{summary.path}: {summary.samples} samples over {summary.duration_s:.3f} s "
          f"({summary.missed_periods} status periods missed)"
          + ("; interrupted" if summary.interrupted else ""), flush=True)
    return EXIT_OK


# ---------------------------------------------------------------------- entry point
def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    from coupled_dmp import __version__

    parser = argparse.ArgumentParser(
        prog=PROGRAM,
        description="Force-coupled and cooperative DMPs with iterative learning control "
        "(Gams et al., IROS 2013).",
    )
    parser.add_argument("--version", action="version", version=f"{PROGRAM} {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="command")
    for add in (_add_figures, _add_stability, _add_run, _add_sweep, _add_generalise, _add_list,
                _add_plot, _add_demo, _add_sim_hardware, _add_record):
        add(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (``sys.argv[1:]`` if None); returns the exit status."""
    parser = build_parser()
    try:
        arguments = parser.parse_args(argv)
    except SystemExit as stop:  # argparse exits on --help and on usage errors
        return int(stop.code or 0)
    try:
        return arguments.handler(arguments)
    except (ValueError, KeyError) as error:
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        print(f"{PROGRAM} {arguments.command}: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except RuntimeError as error:  # a blown-up epoch, a Meshcat port in use, ...
        print(f"{PROGRAM} {arguments.command}: error: {error}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
