"""The force loop with the arm in it (station/loop/force_loop.py) and what it explains.

Measured on the station (docs/contact_oscillation.md): with the soft box's friction at 0.9 the
contact force rang at 20 Hz at a 100 Hz controller, 33.4 Hz at 200 Hz and 100 Hz at 1 kHz, with
about the same amplitude at c = 0.1 and 0.5; without friction, contact-force with c = 1.0 m/N rang
at 46.6 Hz and grew until the pad left the box, while c = 0.5 settled. Those runs had SAP's
contact (linear dissipation, 0.04 s relaxation time); contact-force now runs Hunt-Crossley's
("similar"), so the loops compared with them put SAP back.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from coupled_dmp.station.loop.force_loop import (
    ContactRippleWarning,
    ForceLoop,
    check_arm_gains,
    dent_wall_friction,
    ripple,
)
from coupled_dmp.station.loop.task import force_loop, plan_task
from coupled_dmp.station.scenario import apply_overrides, load_scenario

ROOT = Path(__file__).resolve().parents[2]


def _measured_scenario():
    """contact-force with the contact its measurements were taken with (SAP)."""
    return apply_overrides(load_scenario("contact-force"),
                           "plant_config: {discrete_contact_approximation: sap}", "contact-force")


def _contact_force_loop(rate_hz: float = 200.0) -> ForceLoop:
    scenario = _measured_scenario()
    plan = plan_task(scenario, "contact-force", check_reachability=False)["left"]
    return force_loop(scenario, plan, 2, rate_hz=rate_hz)


@pytest.mark.parametrize("name, overrides, damping_n_s_per_m", [
    ("contact-box", "plant_config: {discrete_contact_approximation: sap}",
     0.04 * 1000.0),  # SAP: relaxation time x stiffness
    ("contact-box", "{}", 0.0),  # Hunt-Crossley at F_d = 0
    ("contact-force", "{}", 5.0 * 4.0),  # Hunt-Crossley: dissipation x the desired 4 N
    ("contact-force", "task: {arms: {left: {coupling: {desired_force: {values_n: [[0, 0, 0], "
                      "[0, 0, 7.0]]}}}}}", 5.0 * 7.0),
    ("contact-box", "plant_config: {discrete_contact_approximation: lagged}", 0.0),  # F_d = 0
])
def test_the_loops_contact_damping_follows_the_contact_approximation(name, overrides,
                                                                     damping_n_s_per_m):
    scenario = load_scenario(name, overrides_text=overrides)
    plan = plan_task(scenario, name, check_reachability=False)["left"]
    loop = force_loop(scenario, plan, 2)
    assert loop.stiffness == 1000.0
    assert loop.damping == pytest.approx(damping_n_s_per_m, rel=1e-12, abs=1e-12)


def _ripple(loop: ForceLoop, c: float, friction: float) -> tuple[float, float]:
    times, forces = loop.simulate(c, 4.0, friction)
    return ripple(forces[times >= 2.0], loop.period)


@pytest.mark.parametrize("rate_hz, measured_hz", [(100.0, 20.0), (200.0, 33.4), (1000.0, 100.0)])
def test_coulomb_friction_in_the_modelled_loop_rings_at_the_measured_frequency(rate_hz,
                                                                               measured_hz):
    loop = _contact_force_loop(rate_hz)
    std, frequency = _ripple(loop, 0.5, 0.3)
    assert frequency == pytest.approx(measured_hz, abs=1.0)
    assert std > 0.2
    # The same gain without friction settles: the loop itself is stable at these rates.
    assert _ripple(loop, 0.5, 0.0)[0] < 1e-3
    assert loop.spectral_radius(0.5) < 1.0


def test_the_relay_cycle_barely_depends_on_the_gain():
    loop = _contact_force_loop()
    low, high = _ripple(loop, 0.1, 0.3)[0], _ripple(loop, 0.5, 0.3)[0]
    assert 0.6 < low / high < 1.0  # measured 0.25 and 0.3 N std at c = 0.1 and 0.5


def test_the_arm_aware_check_passes_the_soft_box_gain_and_refuses_the_ringing_one():
    loop = _contact_force_loop()
    passed = check_arm_gains(loop, 0.5, "z")
    assert passed.damping_ratio > 0.2
    assert 0.5 < passed.c_limit < passed.c_stable < 1.0
    # The loop goes unstable where the station did, at the frequency it rang at.
    with pytest.raises(ValueError, match=r"c = 1\.0 m/N is too large along z.*unstable") as error:
        check_arm_gains(loop, 1.0, "z")
    assert "ringing at 46." in str(error.value)
    assert f"holds up to c = {passed.c_limit:.4g} m/N" in str(error.value)
    # The Appendix's check, which assumes the arm tracks perfectly, allows about 7x more here.
    assert loop.least_damping(1.0)[1] == pytest.approx(46.6, abs=1.0)


def test_the_sensor_reading_the_tools_inertia_lowers_the_soft_box_loops_gain_limit():
    with_inertia = _contact_force_loop()
    scenario = _measured_scenario()
    plan = plan_task(scenario, "contact-force", check_reachability=False)["left"]
    motion = plan.task.motion
    without = ForceLoop(with_inertia.arm, 1000.0, motion.alpha_z, motion.beta_z,
                        motion.duration_s, 0.005, 0.001, sensed="true")
    # Measured: stable up to c = 0.99 m/N with the tool's 0.35 kg in the reading, 1.69 without.
    assert without.largest_gain(0.0) > 1.5 * with_inertia.largest_gain(0.0)


def test_plan_task_refuses_a_gain_that_bounces_off_the_stiff_box_naming_the_largest_c():
    scenario = apply_overrides(load_scenario("contact-short"),
                               "task: {arms: {left: {coupling: {c: 0.04}}}}", "contact-short")
    with pytest.raises(ValueError, match=r"task\.arms\.left\.coupling: c = 0\.04 m/N is too "
                                         r"large along z.*holds up to c = 0\.00"):
        plan_task(scenario, "contact-short")


def test_friction_on_the_soft_box_under_a_desired_force_is_warned_about():
    scenario = apply_overrides(load_scenario("contact-force"), "boxes: {box: {friction: 0.9}}",
                               "contact-force")
    with pytest.warns(ContactRippleWarning, match=r"ring at about 3[34] Hz"):
        plan_task(scenario, "contact-force", check_reachability=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ContactRippleWarning)
        plan_task(load_scenario("contact-force"), "contact-force", check_reachability=False)


def test_dent_wall_friction_grows_with_the_square_of_the_depth():
    one = dent_wall_friction(4.0, 1000.0, 2.27e4, 0.1, 0.9)
    assert dent_wall_friction(8.0, 1000.0, 2.27e4, 0.1, 0.9) == pytest.approx(4.0 * one)
    assert 0.2 < one < 0.6  # 0.3 N reproduces the station's ripple in the model
    assert dent_wall_friction(4.0, 1000.0, 2.27e4, 0.1, 0.0) == 0.0


def _probe():
    spec = importlib.util.spec_from_file_location("contact_ripple_probe",
                                                  ROOT / "tools" / "contact_ripple_probe.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_on_the_station_the_rim_friction_is_a_relay_and_the_frictionless_box_a_spring():
    probe = _probe()
    # Friction 0.9: a third of the travel keeps most of the force (a relay's amplitude is fixed).
    large = probe.station_response(0.9, 33.33, 5e-5)
    small = probe.station_response(0.9, 33.33, 1.5e-5)
    assert large[1] / small[1] > 3.0
    assert small[0] / large[0] > 0.6
    assert -120.0 < large[3] < -80.0
    # No friction: the force follows the travel, at the box's stiffness at 1 Hz.
    spring = probe.station_response(0.0, 1.0, 5e-5)
    assert spring[2] == pytest.approx(1000.0, rel=0.1)
    assert spring[3] < -150.0


def test_cli_refuses_the_soft_box_gain_on_the_stiff_box_before_running(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "coupled_dmp.experiments.cli", "run", "contact-box-stiff",
         "--epochs", "1", "--out", str(tmp_path / "run"),
         "--scenario-text", "task: {arms: {left: {coupling: {c: 0.5}}}}"],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "c = 0.5 m/N is too large along z" in result.stderr
    assert not (tmp_path / "run").exists()


def test_a_force_one_sample_late_lowers_the_stiff_box_limit_below_its_gain():
    scenario = load_scenario("contact-short")
    plan = plan_task(scenario, "contact-short", check_reachability=False)["left"]
    at_once = force_loop(scenario, plan, 2)
    late = force_loop(scenario, plan, 2, reading_delay=1)
    # Seen over LCM with a controller ticking on its own clock, its status up to 5 ms old:
    # c = 0.008 m/N, accepted in-process (damping ratio 0.16), made the pad bounce on the stiff
    # box. The model with the late force puts the limit below it; the LCM path now answers each
    # status instead.
    assert at_once.acceptable(0.008) and not late.acceptable(0.008)
    assert 0.004 < late.largest_gain() < 0.008 < at_once.largest_gain()
    with pytest.raises(ValueError, match="reading_delay must be 0 or 1 \\(samples\\), got 2"):
        force_loop(scenario, plan, 2, reading_delay=2)
