"""The ``coupled-dmp`` command line: in-process through ``main`` and once as a subprocess."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from coupled_dmp.experiments.cli import main

FIGURE_KEYS = ["fig1", "fig2", "fig11", "ilc_contact", "ilc_desired_force", "cooperative"]
# A coarse controller period keeps the smoke runs short (Figs. 1-2 always run at 1 ms).
QUICK_DT = "0.01"


def test_stability_json(capsys):
    code = main(["stability", "--alpha-z", "48", "--beta-z", "12", "--tau", "1", "--c", "0.5",
                 "--k", "1000", "--c2", "1", "--json"])
    captured = capsys.readouterr()
    assert code == 0
    report = json.loads(captured.out)
    assert report["stable"] is True
    # c k = 500, c2 = tau = 1: poles -24 and -24 - 4 c k (derived); -24 +- sqrt(8 c k)/2 j.
    assert sorted(report["velocity_acceleration"]) == [[-2024.0, 0.0], [-24.0, 0.0]]
    imaginary = sorted(pole[1] for pole in report["acceleration"])
    assert imaginary == pytest.approx([-np.sqrt(8 * 500) / 2, np.sqrt(8 * 500) / 2])


def test_stability_human_readable_with_sampled_loop(capsys):
    code = main(["stability", "--c", "0.5", "--k", "1000", "--c2", "1", "--tau", "5",
                 "--dt", "0.001"])
    out = capsys.readouterr().out
    assert code == 0
    assert "velocity + acceleration poles" in out
    assert "acceleration only poles" in out
    assert "spectral radius" in out
    assert "stable: yes" in out


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--c", "-0.5", "--k", "1000"], "c must be >= 0, got -0.5"),
        (["--c", "0.5", "--k", "-1000"], "k must be >= 0, got -1000.0"),
        (["--c", "0.5", "--k", "1000", "--c2", "-1"], "c2 must be >= 0, got -1.0"),
        (["--c", "5", "--k", "1000", "--c2", "1", "--dt", "0.01"], "c=5.0 .* too large for dt"),
        (["--c", "0.5", "--k", "1000", "--tau", "0"], "tau must be > 0"),
    ],
)
def test_stability_bad_gains_exit_non_zero_naming_the_gain(capsys, arguments, message):
    code = main(["stability", *arguments, "--json"])
    captured = capsys.readouterr()
    assert code != 0
    assert captured.out == ""
    assert re.search(message, captured.err)


def test_usage_errors_return_status_two(capsys):
    assert main([]) == 2
    assert main(["stability", "--k", "1"]) == 2
    assert "--c" in capsys.readouterr().err
    assert main(["--help"]) == 0


def test_figures_json_and_pngs(tmp_path, capsys, assert_real_png):
    out_dir = tmp_path / "figures"
    code = main(["figures", "--out", str(out_dir), "--json", "--dt", QUICK_DT])
    captured = capsys.readouterr()
    assert code == 0
    document = json.loads(captured.out)  # exactly one JSON document
    assert list(document) == FIGURE_KEYS
    assert document["ilc_contact"]["dt_s"] == float(QUICK_DT)
    assert document["fig1"]["dt_s"] == 0.001
    assert set(document["fig2"]) >= {"c", "velocity", "velocity_acceleration", "acceleration"}
    assert captured.err == ""  # no progress bar with --json
    for key in FIGURE_KEYS:
        assert_real_png(out_dir / f"{key}.png")


def test_figures_refuses_a_file_as_out(tmp_path, capsys):
    target = tmp_path / "file.txt"
    target.write_text("x")
    assert main(["figures", "--out", str(target), "--quiet"]) == 2
    assert "--out must be a directory" in capsys.readouterr().err


def test_figures_human_readable_with_progress_on_stderr(tmp_path, capsys, monkeypatch,
                                                        assert_real_png):
    # Two quick experiments stand in for all six: this checks the printing, not the physics.
    from coupled_dmp.experiments import one_dof as experiments

    monkeypatch.setattr(
        experiments, "FIGURES", {"fig1": experiments.fig1, "fig11": experiments.fig11}
    )
    code = main(["figures", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 0
    assert f"fig1: {tmp_path / 'fig1.png'}" in captured.out
    assert "min y 0.9297 m" in captured.out
    assert f"fig11: {tmp_path / 'fig11.png'}" in captured.out
    assert "2/2" in captured.err  # the tqdm progress bar
    assert_real_png(tmp_path / "fig11.png")


def test_console_module_in_a_subprocess(tmp_path):
    environment = dict(os.environ)
    command = [sys.executable, "-m", "coupled_dmp.experiments.cli", "stability", "--c", "0.5",
               "--k", "1000", "--c2", "1", "--json"]
    completed = subprocess.run(
        command, capture_output=True, text=True, env=environment, cwd=tmp_path, timeout=120
    )
    assert completed.returncode == 0, completed.stderr
    assert json.loads(completed.stdout)["stable"] is True
    completed = subprocess.run(
        command[:5] + ["-0.5"] + command[6:], capture_output=True, text=True, env=environment,
        cwd=tmp_path, timeout=120,
    )
    assert completed.returncode == 2
    assert "c must be >= 0, got -0.5" in completed.stderr


def test_cli_does_not_import_drake(tmp_path):
    environment = dict(os.environ)
    script = (
        "import sys\n"
        "from coupled_dmp.experiments.cli import main\n"
        "import coupled_dmp.experiments.one_dof, coupled_dmp.experiments.one_dof_figures\n"
        "code = main(['stability', '--c', '0.5', '--k', '100', '--json'])\n"
        "sys.exit(code if 'pydrake' not in sys.modules else 99)\n"
    )
    completed = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=environment,
        cwd=tmp_path, timeout=120,
    )
    assert completed.returncode == 0, completed.stderr
    assert json.loads(completed.stdout)["stable"] is True


def test_version_and_list_as_json(capsys):
    from coupled_dmp import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"coupled-dmp {__version__}"
    assert main(["list", "--json"]) == 0
    entries = {entry["name"]: entry for entry in json.loads(capsys.readouterr().out)}
    assert entries["contact-box"]["kind"] == "task"
    assert entries["contact-box"]["analysis"] == "contact"
    assert entries["press-box"] == {"name": "press-box", "kind": "station", "analysis": None,
                                    "description": entries["press-box"]["description"]}
    assert entries["press-box"]["description"]


def test_a_malformed_scenario_file_is_one_line_naming_the_flag_and_the_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("mine:\n  arms: [\n")
    assert main(["list", "--scenario-file", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"coupled-dmp list: error: --scenario-file: malformed YAML in {bad}, "
                          "line 3, column 1:"), err
    assert len(err.splitlines()) == 1


def test_a_second_run_into_a_used_folder_is_told_to_pass_resume(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    code = main(["run", "contact-short", "--epochs", "1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"--out '{out}' already holds results (summary.json): pass --resume" in err
    assert "resume=True" not in err
    assert (out / "summary.json").read_text() == "{}"


@pytest.mark.parametrize("arguments, message", [
    (["--lcm-url", "tcp://localhost"], "--lcm-url must start with one of"),
    (["--lcm-url", "memq://", "--duration", "0"], "--duration must be a number > 0 \\(s\\), got 0"),
    (["--lcm-url", "memq://", "--realtime-rate", "-2"], "--realtime-rate must be a number >= 0"),
    (["--lcm-url", "memq://", "--port", "7001"], "--port needs --meshcat"),
    (["--lcm-url", "memq://", "--scenario-text", "{controller_rate_hz: -1}"],
     "controller_rate_hz"),
    (["--lcm-url", "memq://", "--wrench-stops-after", "-1"],
     "--wrench-stops-after must be a number >= 0 \\(s\\), got -1"),
])
def test_sim_hardware_bad_arguments_exit_two_naming_them(capsys, arguments, message):
    assert main(["sim-hardware", "contact-short", *arguments]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_sim_hardware_runs_for_its_duration(capsys):
    code = main(["sim-hardware", "contact-short", "--lcm-url", "memq://", "--duration", "0.05",
                 "--realtime-rate", "0"])
    out = capsys.readouterr().out
    assert code == 0
    assert "left: command IIWA_COMMAND_LEFT, status IIWA_STATUS_LEFT, wrench WRIST_FT_LEFT" in out
    assert "ran 0.05 s simulated; 0 reset(s)" in out
    assert "mode: free-running: does not wait for commands, uses the newest" in out
    assert re.search("real-time factor [0-9.]+ \\(0.050 s simulated in [0-9.]+ s of wall time; "
                     "as fast as it goes\\)", out), out


def test_sim_hardware_in_lock_step_says_so(capsys, monkeypatch):
    from coupled_dmp.station.lcm import robot

    given = {}
    real = robot.run_sim_hardware

    def recorded(*arguments, **keywords):
        given.update(keywords)
        return real(*arguments, **keywords)

    monkeypatch.setattr(robot, "run_sim_hardware", recorded)
    code = main(["sim-hardware", "contact-short", "--lcm-url", "memq://", "--duration", "0.02",
                 "--realtime-rate", "0", "--lock-step", "--reset", "station"])
    assert code == 0
    out = capsys.readouterr().out
    assert "mode: lock-step: waits for the controller's answer" in out
    assert "on a reset message: the whole station back at the scenario's start" in out
    assert given["lock_step"] is True and given["reset"] == "station"


def test_sim_hardware_without_a_url_uses_the_scenarios_bus(capsys):
    buses = ("{lcm_buses: {arms: {lcm_url: 'memq://'}}, "
             "model_drivers: {left: {lcm_bus: arms}}}")
    code = main(["sim-hardware", "contact-short", "--scenario-text", buses, "--duration", "0.02",
                 "--realtime-rate", "0"])
    assert code == 0
    assert "reset: COUPLED_DMP_RESET; bus memq://" in capsys.readouterr().out


def test_run_over_lcm_passes_the_experiments_analysis_and_the_driver(monkeypatch, tmp_path,
                                                                     capsys):
    # What `run --lcm-url` hands the LCM runner: the scenario's own analysis (as in-process)
    # and the driver layout; the runner itself is stood in for.
    from coupled_dmp.station.lcm import controller

    calls = []

    def runner(scenario, epochs, out, url, **options):
        calls.append(options)
        return [{"epoch": 1, "wall_time_s": 1.0, "latency_p99_ms": 1.0, "late_ticks": 0,
                 "ticks": 1, "skipped_ticks": 0, "peak_bar_force_N": 2.0,
                 "peak_torque_Nm": 1.5, "min_obstacle_clearance_m": 0.03}]

    monkeypatch.setattr(controller, "run_lcm_epochs", runner)
    code = main(["run", "bimanual-carry", "--epochs", "1", "--out", str(tmp_path / "lcm"),
                 "--lcm-url", "memq://", "--driver", "shared"])
    assert code == 0, capsys.readouterr().err
    (options,) = calls
    assert options["driver"] == "shared"
    assert options["analysis"].__name__ == "coupled_dmp.experiments.carry"
    # Its epoch line shows the carry's own figures beside the link's.
    assert ("epoch 1: peak bar force 2.00 N, torque z 1.50 N m, clearance 30.0 mm, latency "
            "p99 1.00 ms, late 0/1, skipped 0") in capsys.readouterr().out


@pytest.mark.parametrize("arguments, message", [
    (["--lcm", "--lcm-url", "memq://"], "give --lcm-url or --lcm, not both"),
    (["--lcm-url", "tcp://robot"], "--lcm-url must start with one of"),
    (["--lcm", "--meshcat"], "--meshcat does not go with --lcm-url or --lcm"),
    (["--lcm-url", "memq://", "--max-missed-periods", "0"],
     "--max-missed-periods must be an integer >= 1, got 0"),
    (["--max-missed-periods", "5"], "--max-missed-periods goes with --lcm-url or --lcm"),
    (["--driver", "shared"], "--driver goes with --lcm-url or --lcm"),
])
def test_run_over_lcm_bad_arguments_exit_two_naming_them(capsys, tmp_path, arguments, message):
    code = main(["run", "contact-short", "--epochs", "1", "--out", str(tmp_path / "lcm"),
                 *arguments])
    assert code == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "lcm").exists()
