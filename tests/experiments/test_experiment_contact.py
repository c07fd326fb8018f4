"""Section IV-A on the station: the contact-box and contact-force scenarios and their analysis.

The full runs (10 and 9 epochs of 16 s) are far too long for the tests; here each scenario runs
four epochs of a shortened motion (the same start and goal in 3 s instead of 15 s, with c scaled
by the same factor, c / tau unchanged, so that the loop is as stiff as the full one's): the
analysis' metrics, figures and targets are checked on its first epoch and on synthetic arrays,
and the learning over the four epochs on all of them.
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.experiments import contact as analysis_contact
from coupled_dmp.experiments.cli import main
from coupled_dmp.experiments.registry import run_experiment
from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.runs import results
from coupled_dmp.station.runs.results import read_summary
from coupled_dmp.station.scenario import apply_overrides, load_scenario

SHORT_DURATION_S = 3.0
#: The paper's motion: 1.35 -> 1.0 m; the box's top face at 1.08 m.
START_Z_M, GOAL_Z_M, TOP_Z_M = 1.35, 1.0, 1.08


def _crossing_fraction() -> float:
    """s in [0, 1] where the minimum-jerk fraction 10 s^3 - 15 s^4 + 6 s^5 reaches the box top."""
    fraction = (START_Z_M - TOP_Z_M) / (START_Z_M - GOAL_Z_M)
    roots = np.roots([6.0, -15.0, 10.0, 0.0, 0.0, -fraction])
    real = roots[np.abs(roots.imag) < 1e-12].real
    return float(real[(real >= 0.0) & (real <= 1.0)][0])


SHORT_CROSSING_S = round(_crossing_fraction() * SHORT_DURATION_S, 3)
#: contact-box's 1 Hz Q filter on the 5x faster motion.
SHORT_Q_FILTER_HZ = 1.0 * 15.0 / SHORT_DURATION_S
SHORT = {
    "contact-box": (
        f"task: {{settle_time_s: 0.3, arms: {{left: {{motion: {{duration_s: {SHORT_DURATION_S}}},"
        f" coupling: {{c: 0.1}}, ilc: {{q_filter_hz: {SHORT_Q_FILTER_HZ}}}}}}}}}"),
    "contact-force": (
        f"task: {{settle_time_s: 0.3, arms: {{left: {{motion: {{duration_s: {SHORT_DURATION_S}}},"
        f" coupling: {{c: 0.1, desired_force: {{breaks: [0.0, {SHORT_CROSSING_S}]}}}}}}}}}}"),
}


# ---------------------------------------------------------------------- the named scenarios
#: Each scenario's ILC (Q, L, Q filter in Hz): contact-box's Q filter at 1 Hz with Q = 1 in place
#: of the paper's scalar Q = 0.99, for the sensor's noise (scenarios.yaml says why).
ILC_GAINS = {"contact-box": (1.0, 1.0, 1.0), "contact-force": (0.99, 1.0, 15.0)}


@pytest.mark.parametrize("name", ["contact-box", "contact-force"])
def test_scenarios_keep_the_papers_motion_and_gains_and_pass_the_gain_check(name):
    scenario = load_scenario(name)
    task = scenario.task.arms["left"]
    assert scenario.task.analysis == "contact"
    assert scenario.plant_config.discrete_contact_approximation == "similar"
    assert task.motion.duration_s == 15.0 and task.motion.displacement_m == [0.0, 0.0, -0.35]
    assert task.coupling.c == 0.5
    assert (task.ilc.q, task.ilc.l, task.ilc.q_filter_hz) == ILC_GAINS[name]
    assert task.coupling.coupled_axes == [False, False, True] and task.ilc.enabled
    plan = plan_task(scenario, name, check_reachability=False)["left"]
    np.testing.assert_allclose(plan.start_m[2], START_Z_M, atol=1e-4)
    np.testing.assert_allclose(plan.goal_m[2], GOAL_Z_M, atol=1e-4)
    assert plan.gain_check is not None and plan.gain_check.spectral_radius < 1.0
    assert analysis_contact.box_top_below(scenario, plan.start_m) == pytest.approx(TOP_Z_M)
    start, source = analysis_contact.contact_phase_start(scenario, plan.start_m)
    # Both scenarios' contact phase starts where the uncoupled motion meets the box top.
    assert start == pytest.approx(_crossing_fraction() * 15.0, abs=2e-3)
    assert source == ("desired-force schedule" if name == "contact-force"
                      else "uncoupled motion reaches the box top")


# ---------------------------------------------------------------------- metrics, synthetic
def _synthetic_epoch(rate_hz: float = 200.0) -> dict[str, np.ndarray]:
    """A contact-box-like epoch: the pad follows the paper's path down to 1.078 m; the force is
    0 until 10 s, then 2 N with one 3 N sample at 10.5 s; F_d = 0, so e = F."""
    times = np.arange(0.0, 16.0 + 0.5 / rate_hz, 1.0 / rate_hz)
    s = np.clip(times / 15.0, 0.0, 1.0)
    path = START_Z_M + (GOAL_Z_M - START_Z_M) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    position = np.tile([0.6, 0.4, 0.0], (times.size, 1))
    position[:, 2] = np.maximum(path, 1.078)
    force = np.zeros((times.size, 3))
    force[times >= 10.0, 2] = 2.0
    force[np.argmin(np.abs(times - 10.5)), 2] = 3.0
    force[:, 0] = 0.7  # an uncoupled axis: ignored
    error = force.copy()
    error[:, :2] = 0.0
    desired = np.tile([0.6, 0.4, START_Z_M], (times.size, 1))
    return {"time_s": times, "left.wrist_force_n": force, "left.force_error_n": error,
            "left.measured_position_m": position, "left.desired_position_m": desired}


def test_epoch_metrics_of_synthetic_arrays():
    arrays = _synthetic_epoch()
    metrics = analysis_contact.epoch_metrics(load_scenario("contact-box"), arrays)
    crossing = _crossing_fraction() * 15.0
    times, force = arrays["time_s"], arrays["left.wrist_force_n"][:, 2]
    in_phase = times >= crossing
    assert metrics["contact_axis"] == "z"
    assert metrics["contact_phase_start_s"] == pytest.approx(crossing, abs=1e-4)
    assert metrics["contact_peak_force_N"] == 3.0
    assert metrics["contact_peak_time_s"] == pytest.approx(10.5)
    assert metrics["contact_onset_s"] == pytest.approx(10.0)
    assert metrics["contact_rms_force_error_N"] == pytest.approx(
        np.sqrt(np.mean(force[in_phase] ** 2)))
    assert metrics["contact_mean_force_N"] == pytest.approx(force[in_phase].mean())
    assert metrics["contact_desired_force_N"] == 0.0
    assert metrics["contact_final_force_N"] == 2.0
    assert metrics["contact_box_top_m"] == pytest.approx(TOP_Z_M)
    assert metrics["contact_penetration_m"] == pytest.approx(0.002, abs=1e-9)
    assert metrics["contact_true_onset_s"] is None  # no true force in these arrays
    json.dumps(metrics, allow_nan=False)  # JSON-able, as the summary needs


def test_true_onset_is_where_the_plants_force_appears_not_the_sensors():
    # The sensor reads the tool's inertia as force before the touch; the true onset ignores it.
    arrays = _synthetic_epoch()
    times = arrays["time_s"]
    true_force = arrays["left.wrist_force_n"].copy()
    arrays["left.wrist_force_n"][(times >= 9.9) & (times < 10.0), 2] = 0.3  # inertia read
    arrays["left.true_force_n"] = true_force
    metrics = analysis_contact.epoch_metrics(load_scenario("contact-box"), arrays)
    assert metrics["contact_onset_s"] == pytest.approx(9.9)
    assert metrics["contact_true_onset_s"] == pytest.approx(10.0)


def test_epoch_metrics_with_a_desired_force_take_the_contact_phase_from_the_schedule():
    arrays = _synthetic_epoch()
    times = arrays["time_s"]
    desired = np.where(times >= 9.814, 4.0, 0.0)
    arrays["left.force_error_n"][:, 2] = arrays["left.wrist_force_n"][:, 2] - desired
    metrics = analysis_contact.epoch_metrics(load_scenario("contact-force"), arrays)
    in_phase = times >= 9.814
    assert metrics["contact_phase_start_s"] == 9.814
    assert metrics["contact_phase_source"] == "desired-force schedule"
    assert metrics["contact_desired_force_N"] == pytest.approx(4.0)
    expected = np.sqrt(np.mean(arrays["left.force_error_n"][in_phase, 2] ** 2))
    assert metrics["contact_rms_force_error_N"] == pytest.approx(expected)


def test_the_contact_phase_starts_at_a_true_contact_before_the_desired_force_step():
    # A learned approach that strikes the box one sample before the F_d step: the judged
    # contact phase starts at the strike and counts its error; the planned one, from the step,
    # does not.
    arrays = _synthetic_epoch()
    times = arrays["time_s"]
    desired = np.where(times >= 9.814, 4.0, 0.0)
    true_force = np.where(times >= 9.81 - 1e-9, 4.0, 0.0)
    true_force[np.argmin(np.abs(times - 9.81))] = 2.5  # the strike, before F_d is on
    arrays["left.wrist_force_n"][:, 2] = true_force
    arrays["left.force_error_n"][:, 2] = true_force - desired
    arrays["left.true_force_n"] = np.zeros((times.size, 3))
    arrays["left.true_force_n"][:, 2] = true_force
    metrics = analysis_contact.epoch_metrics(load_scenario("contact-force"), arrays)
    assert metrics["contact_planned_start_s"] == 9.814
    assert metrics["contact_planned_source"] == "desired-force schedule"
    assert metrics["contact_true_onset_s"] == pytest.approx(9.81)
    assert metrics["contact_phase_start_s"] == pytest.approx(9.81)
    assert metrics["contact_phase_source"] == "first true contact"
    judged, planned = times >= 9.81 - 1e-9, times >= 9.814 - 1e-9
    error = true_force - desired
    assert error[planned].max() == 0.0 and error[judged].max() == 2.5
    for prefix in ("contact_", "contact_true_"):
        assert metrics[f"{prefix}rms_force_error_N"] == pytest.approx(
            np.sqrt(np.mean(error[judged] ** 2)))
        assert metrics[f"{prefix}planned_rms_force_error_N"] == 0.0
    # Without a true force the phase is the planned one.
    del arrays["left.true_force_n"]
    metrics = analysis_contact.epoch_metrics(load_scenario("contact-force"), arrays)
    assert metrics["contact_phase_start_s"] == 9.814
    assert metrics["contact_rms_force_error_N"] == metrics["contact_planned_rms_force_error_N"]


def test_contact_analysis_refuses_a_scenario_without_an_environment_coupling():
    with pytest.raises(ValueError, match="coupling.mode 'environment'"):
        analysis_contact.contact_arm(load_scenario("bimanual-spring-short"))


def test_evaluate_checks_the_target_epoch_and_ignores_other_scenarios():
    def summary(name, key, values):
        return {"scenario_name": name,
                "epochs": [{"epoch": i + 1, key: v} for i, v in enumerate(values)]}

    peaks = [2.0, 1.0, 0.8, 0.7, 0.6, 0.55, 0.5, 0.45, 0.42, 0.4]
    ((value, text, met),) = analysis_contact.evaluate(
        summary("contact-box", "contact_peak_force_N", peaks)).values()
    assert value == pytest.approx(0.2) and met and "epoch 10" in text
    ((value, _, met),) = analysis_contact.evaluate(
        summary("contact-box", "contact_peak_force_N", peaks[:3])).values()
    assert value == pytest.approx(0.4) and not met  # too few epochs, and above 25 %
    errors = [1.6, 0.4, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.6]
    ((value, _, met),) = analysis_contact.evaluate(
        summary("contact-force", "contact_rms_force_error_N", errors)).values()
    assert value == 0.6 and not met
    # An epoch above epoch 1's peak fails the target even when the last one meets the ratio.
    ((value, text, met),) = analysis_contact.evaluate(
        summary("contact-box-stiff", "contact_peak_force_N", [2.0, 2.5] + peaks[2:])).values()
    assert value == pytest.approx(0.2) and not met and "highest 2.500 N" in text
    ((_, _, met),) = analysis_contact.evaluate(
        summary("contact-box-stiff", "contact_peak_force_N", peaks)).values()
    assert met
    assert analysis_contact.evaluate(summary("contact-short", "x", [1.0])) == {}
    assert set(analysis_contact.TARGETS) == {"contact-box", "contact-box-stiff", "contact-force"}


def test_evaluate_judges_the_true_force_when_every_epoch_has_it():
    # The sensor's RMS error stays at its 0.6 N noise; the true force's falls to 0.3 N.
    records = [{"epoch": i + 1, "contact_rms_force_error_N": 0.6,
                "contact_true_rms_force_error_N": 0.3, "contact_true_peak_force_N": 5.0,
                "contact_peak_force_N": 5.0} for i in range(9)]
    ((value, text, met),) = analysis_contact.evaluate(
        {"scenario_name": "contact-force", "epochs": records}).values()
    assert value == 0.3 and met and "(N; true force; wrist sensor 0.600 N)" in text
    records[0]["contact_true_peak_force_N"] = None  # a folder from before the true force
    ((value, text, met),) = analysis_contact.evaluate(
        {"scenario_name": "contact-force", "epochs": records}).values()
    assert value == 0.6 and not met and "(N; wrist sensor;" in text


# ---------------------------------------------------------------------- four short epochs each
#: Epochs of each shortened run: enough to see the ILC learn, fewer than either target epoch.
SHORT_EPOCHS = 4


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """name -> (result folder, records) of SHORT_EPOCHS shortened epochs, each run only once."""
    runs = {}

    def run(name):
        if name not in runs:
            out = tmp_path_factory.mktemp(name)
            scenario = load_scenario(name, overrides_text=SHORT[name])
            records = run_experiment(scenario, SHORT_EPOCHS, out, quiet=True,
                                     scenario_name=name)
            runs[name] = (out, tuple(records))
        return runs[name]

    return run


#: contact-force with one feature of its learning switched off: the learning from the reading
#: alone (no tool inertia compensation), and the paper's plain update (30 kernels, no Q filter, a
#: one-sample lead, no compensation). Each runs ``VARIANT_EPOCHS`` shortened epochs.
VARIANTS = {
    "no compensation": "task: {arms: {left: {ilc: {compensate_tool_inertia: false}}}}",
    "plain update": ("task: {arms: {left: {ilc: {n_kernels: 30, q_filter_hz: 0, lead_s: 0,"
                     " compensate_tool_inertia: false}}}}"),
}
VARIANT_EPOCHS = 2
DESIRED_FORCE_N = 4.0


@pytest.fixture(scope="module")
def variant_runs(tmp_path_factory):
    """variant -> records of VARIANT_EPOCHS shortened contact-force epochs, each run once."""
    runs = {}

    def run(variant):
        if variant not in runs:
            scenario = apply_overrides(
                load_scenario("contact-force", overrides_text=SHORT["contact-force"]),
                VARIANTS[variant])
            runs[variant] = tuple(run_experiment(
                scenario, VARIANT_EPOCHS, tmp_path_factory.mktemp("variant"), quiet=True,
                scenario_name="contact-force"))
        return runs[variant]

    return run


def _impact_overshoot_n(record):
    """How far the plant's true force on the pad peaks above F_d (N): the impact's."""
    return record["contact_true_peak_force_N"] - DESIRED_FORCE_N


@pytest.fixture(scope="module", params=["contact-box", "contact-force"])
def short_run(request, short_runs):
    """(name, result folder, the record of the first, still unlearned, epoch)."""
    name = request.param
    out, records = short_runs(name)
    return name, out, records[0]


def test_short_epoch_touches_the_box_and_records_the_contact_metrics(short_run):
    name, _, record = short_run
    assert record["contact_phase_start_s"] == pytest.approx(SHORT_CROSSING_S, abs=2e-3)
    assert record["contact_peak_force_N"] > 1.0  # it really presses on the box
    # The force coupling holds the pad within millimetres of the box top.
    assert 0.0 < record["contact_penetration_m"] < 0.02
    assert abs(record["contact_onset_s"] - SHORT_CROSSING_S) < 0.1
    if name == "contact-force":
        assert record["contact_desired_force_N"] == pytest.approx(4.0)


def test_short_epoch_rms_error_is_that_of_the_measured_force(short_run):
    # The RMS error recomputed from the saved wrist force and the scenario's own F_d schedule
    # (0 N, or 4 N from the crossing on), not from the logged error the analysis reads.
    name, out, record = short_run
    with np.load(out / "epoch_001.npz") as data:
        times, force = data["time_s"], data["left.wrist_force_n"][:, 2]
    in_phase = times >= SHORT_CROSSING_S - 1e-9
    desired = 4.0 if name == "contact-force" else 0.0
    expected = np.sqrt(np.mean((force[in_phase] - desired) ** 2))
    assert record["contact_rms_force_error_N"] == pytest.approx(expected, rel=1e-9)
    # Unlearned, the feedback alone leaves a large error: measured 7.77 N (contact-box) and
    # 7.27 N (contact-force), far above contact-force's 0.5 N target.
    assert record["contact_rms_force_error_N"] > 2.0


def test_short_epoch_records_the_true_contact_force_beside_the_sensors(short_run):
    name, out, record = short_run
    with np.load(out / "epoch_001.npz") as data:
        true_force = data["left.true_force_n"][:, 2]
    assert record["contact_true_peak_force_N"] == pytest.approx(np.abs(true_force).max())
    # Without sensor noise the two agree over the contact phase (mean measured 7.65 against
    # 7.70 N on contact-box); their peaks differ by the tool's inertia, which the sensor reads.
    assert record["contact_true_mean_force_N"] == pytest.approx(record["contact_mean_force_N"],
                                                                rel=0.05)
    assert record["contact_true_rms_force_error_N"] > 2.0
    assert record["true_peak_force_N"] >= record["contact_true_peak_force_N"]
    assert record["arms"]["left"]["true_peak_force_N"] == record["true_peak_force_N"]


def test_with_sensor_noise_the_true_force_shows_the_learning_the_sensor_hides(tmp_path):
    scenario = load_scenario("contact-box", overrides_text=SHORT["contact-box"])
    scenario = apply_overrides(scenario, "{sensor: {force_noise_std_n: 0.5, seed: 1}}")
    records = run_experiment(scenario, SHORT_EPOCHS, tmp_path, quiet=True,
                             scenario_name="contact-box")
    sensor = [record["contact_rms_force_error_N"] for record in records]
    true = [record["contact_true_rms_force_error_N"] for record in records]
    # Measured RMS errors over the contact phase, true 7.81, 1.23, 0.47, 0.48 N: the learning
    # takes the force down by over an order of magnitude in two epochs; after that it sits at
    # the noise's floor (the feedback of the noise and each epoch's tare, which no learning can
    # repeat), where the sensor's figure is mostly its own 0.5 N noise and the true one below.
    assert true[1] < 0.2 * true[0] and max(true[2:]) < 0.1 * true[0], true
    assert true[-1] < 0.85 * sensor[-1], (true, sensor)
    assert sensor[-1] > 0.5
    summary = read_summary(tmp_path)
    assert summary["epochs"][-1]["true_rms_force_error_N"] < summary["epochs"][-1][
        "rms_force_error_N"]


def test_short_epoch_figures_are_drawn_from_the_result_folder(short_run, capsys,
                                                              assert_real_png):
    name, out, _ = short_run
    assert main(["plot", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    expected = [out / f"{name}.png", out / f"{name}_epochs.png"]
    assert [Path(line) for line in printed] == expected
    for path in expected:
        image = assert_real_png(path)
        assert image.shape[0] > 400 and image.shape[1] > 600
        assert path.stat().st_size < 300_000


def test_contact_box_peak_force_falls_every_epoch(short_runs):
    out, records = short_runs("contact-box")
    peaks = [record["contact_peak_force_N"] for record in records]
    # Measured 8.58, 2.76, 1.72, 1.40 N: the ILC lowers the peak in every epoch (an ILC that
    # learned nothing would repeat epoch 1's 8.58 N).
    assert all(later < earlier for earlier, later in pairwise(peaks)), peaks
    # Epoch 4 / epoch 1 measured 0.163; with the paper's scalar Q = 0.99, no Q filter and SAP
    # contact it was 0.375: at most 0.3.
    assert peaks[-1] <= 0.3 * peaks[0], peaks
    # The pad stays on the box top: the deepest point of epoch 4 measured 2.4 mm below it, less
    # than epoch 1's 8.6 mm.
    assert records[-1]["contact_penetration_m"] < 0.5 * records[0]["contact_penetration_m"]
    summary, _ = results.read_results(out)
    ((ratio, text, met),) = analysis_contact.evaluate(summary).values()
    # Fewer epochs than the target's 10: epoch 4 is judged, on the true force, and not met.
    true_peaks = [record["contact_true_peak_force_N"] for record in records]
    assert ratio == pytest.approx(true_peaks[-1] / true_peaks[0]) and "epoch 4" in text
    assert "(true force)" in text
    assert met is False


def test_contact_force_rms_error_falls_every_epoch(short_runs):
    out, records = short_runs("contact-force")
    errors = [record["contact_rms_force_error_N"] for record in records]
    # Measured 7.28, 1.00, 0.369, 0.322 N: falling in every epoch, epoch 4 at 4 % of epoch 1.
    assert all(later < earlier for earlier, later in pairwise(errors)), errors
    assert errors[-1] <= 0.1 * errors[0], errors
    # Epoch 4's mean force is close to F_d = 4 N (measured 4.04 N; epoch 1: 11.1 N).
    assert records[-1]["contact_mean_force_N"] == pytest.approx(4.0, abs=0.25)
    summary, _ = results.read_results(out)
    ((value, text, met),) = analysis_contact.evaluate(summary).values()
    # Judged on the true force over the judged contact phase (measured 0.239 N in epoch 4, the
    # impact's transients included), in epoch 4 of the target's 9, so not met.
    assert value == pytest.approx(records[-1]["contact_true_rms_force_error_N"])
    assert "epoch 4" in text and "true force" in text and "planned start" in text
    assert met is False


def test_contact_force_learns_from_the_force_on_the_pad_not_its_inertia(short_runs,
                                                                         variant_runs):
    # contact-force learns from the reading plus the pad's inertia m a
    # (ilc.compensate_tool_inertia), i.e. from the force on the pad. Learning from the reading
    # alone, the ILC takes the inertia force the sensor reads while the pad decelerates at the
    # impact for contact force, and the true force overshoots F_d more there: measured in epoch
    # 2, 1.08 N with the compensation against 2.12 N without (epoch 1, before any learning: the
    # same peak, 12.09 N).
    assert load_scenario("contact-force").task.arms["left"].ilc.compensate_tool_inertia
    _, records = short_runs("contact-force")
    uncompensated = variant_runs("no compensation")
    assert records[0]["contact_true_peak_force_N"] == pytest.approx(
        uncompensated[0]["contact_true_peak_force_N"], rel=1e-9)
    epoch = VARIANT_EPOCHS - 1
    compensated_overshoot = _impact_overshoot_n(records[epoch])
    uncompensated_overshoot = _impact_overshoot_n(uncompensated[epoch])
    assert compensated_overshoot < 0.85 * uncompensated_overshoot, (
        compensated_overshoot, uncompensated_overshoot)


def test_contact_force_learns_better_than_the_papers_plain_update(short_runs, variant_runs):
    # The present learning (1000 kernels, a 15 Hz Q filter, a six-sample lead, the inertia
    # compensation) against the paper's plain update (30 kernels, no filter, a one-sample lead,
    # no compensation) at the same epoch: the impact's true overshoot over F_d measured 1.08
    # against 4.47 N in epoch 2, and the contact-phase RMS error of the true force 0.973 against
    # 1.241 N. (The shortened motion squeezes 15 s into 3 s, so the plain update's 30 kernels are
    # five times finer in time than in the full run: the error after the impact differs little
    # here.)
    _, records = short_runs("contact-force")
    plain = variant_runs("plain update")
    epoch = VARIANT_EPOCHS - 1
    assert _impact_overshoot_n(records[epoch]) < 0.8 * _impact_overshoot_n(plain[epoch]), (
        records[epoch]["contact_true_peak_force_N"], plain[epoch]["contact_true_peak_force_N"])
    assert (records[epoch]["contact_true_rms_force_error_N"]
            < plain[epoch]["contact_true_rms_force_error_N"])


def test_a_tare_takes_a_sensor_offset_out_and_contact_force_tracks_the_true_force(tmp_path):
    # A sensor offset of a few newtons and a torque offset (tool frame), as a real F/T sensor
    # has before it is zeroed: the tare before each epoch finds it, and the run learns as
    # without it; with the tare off the learning tracks F_d on the offset reading, and the true
    # force ends off by about the offset along the tool's axis.
    offset = "{sensor: {force_bias_n: [1.5, -2.0, 3.0], torque_bias_nm: [0.1, -0.2, 0.05]}}"
    base = load_scenario("contact-force", overrides_text=SHORT["contact-force"])
    runs = {}
    for label, overrides in (("clean", "{}"), ("offset", offset),
                             ("untared", offset.replace("}}", "}, task: {tare_s: 0}}", 1))):
        scenario = apply_overrides(base, overrides)
        runs[label] = run_experiment(scenario, 2, tmp_path / label, quiet=True,
                                     scenario_name="contact-force")
    key = "contact_true_rms_force_error_N"
    clean = [record[key] for record in runs["clean"]]
    tared = [record[key] for record in runs["offset"]]
    untared = [record[key] for record in runs["untared"]]
    np.testing.assert_allclose(tared, clean, rtol=1e-3)
    assert untared[-1] > clean[-1] + 1.0, (untared, clean)
    found = runs["offset"][-1]["wrist_offset"]["left"]
    np.testing.assert_allclose(found["force_T_n"], [1.5, -2.0, 3.0], atol=1e-3)
    np.testing.assert_allclose(found["torque_T_nm"], [0.1, -0.2, 0.05], atol=1e-3)
