"""Value checks of a loaded scenario: every value is checked here, once, before anything is built;
the station, the loop and the systems then trust what they are given."""

import numpy as np
from pydrake.systems.analysis import GetIntegrationSchemes

from coupled_dmp.controllers.coupling import FORCE_COUPLING_LEVELS
from coupled_dmp.controllers.demonstration import SAMPLES_PER_KERNEL, DemonstrationError
from coupled_dmp.controllers.force_sources import SCHEDULE_INTERPOLATIONS, SCHEDULE_VARIABLES
from coupled_dmp.controllers.ilc import UPDATES as ILC_UPDATES
from coupled_dmp.controllers.validation import (
    as_finite_array,
    is_number,
    require,
    require_all_positive,
    require_in_half_open_unit,
    require_in_unit_interval,
    require_int_at_least,
    require_non_negative,
    require_one_of,
    require_positive,
)
from coupled_dmp.models import NUM_ARM_JOINTS
from coupled_dmp.station.scenario.drivers import check_driver
from coupled_dmp.station.scenario.recorded import (
    demonstration_files,
    motion_demonstrations,
    periods_duration_s,
)
from coupled_dmp.station.scenario.schema import (
    ARM_NAMES,
    AVOIDANCE_DISTANCES,
    CONTACT_MODELS,
    CONTROLLER_FORMS,
    COUPLING_MODES,
    DEMONSTRATION_FRAMES,
    DEMONSTRATIONS,
    DISCRETE_CONTACT_APPROXIMATIONS,
    HOLD_ATTACHMENTS,
    LCM_SCHEMES,
    OBSTACLE_SHAPES,
    TOOL_KINDS,
    ArmTaskConfig,
    CouplingConfig,
    DemonstrationConfig,
    ForceScheduleConfig,
    GoalScheduleConfig,
    ILCConfig,
    MotionConfig,
    Pose,
    Scenario,
    ilc_lead_samples,
    spring_coupling,
)


def _check_pose(path: str, pose: Pose) -> None:
    as_finite_array(f"{path}.xyz_m", pose.xyz_m, (3,))
    as_finite_array(f"{path}.rpy_deg", pose.rpy_deg, (3,))


def validate_scenario(scenario: Scenario, label: str = "scenario") -> None:
    """Checks the values of ``scenario`` before anything is built.

    Raises:
        ValueError: naming ``label``, the dotted field and the offending value.
    """
    try:
        _validate(scenario)
    except ValueError as error:
        raise ValueError(f"scenario {label!r}: {error}") from error


def _validate(scenario: Scenario) -> None:
    plant = scenario.plant_config
    require_positive("plant_config.time_step (the station needs a discrete plant)",
                     plant.time_step)
    require_one_of("plant_config.contact_model", plant.contact_model, CONTACT_MODELS)
    require_one_of("plant_config.discrete_contact_approximation",
                   plant.discrete_contact_approximation, DISCRETE_CONTACT_APPROXIMATIONS)
    simulator = scenario.simulator_config
    require_one_of("simulator_config.integration_scheme", simulator.integration_scheme,
                   tuple(GetIntegrationSchemes()))
    require_positive("simulator_config.max_step_size", simulator.max_step_size)
    require_positive("controller_rate_hz", scenario.controller_rate_hz)
    require_one_of("controller_form", scenario.controller_form, CONTROLLER_FORMS)

    require(len(scenario.arms) > 0, "arms", dict(scenario.arms), "at least one arm")
    for driver_name in scenario.model_drivers:
        require_one_of(f"model_drivers.{driver_name} (an arm of arms)", driver_name,
                       tuple(scenario.arms))
    for bus_name, bus in scenario.lcm_buses.items():
        require(isinstance(bus.lcm_url, str) and bus.lcm_url.startswith(LCM_SCHEMES),
                f"lcm_buses.{bus_name}.lcm_url", bus.lcm_url,
                f"an LCM URL starting with one of {list(LCM_SCHEMES)}")
        require(bus.channel_suffix == "", f"lcm_buses.{bus_name}.channel_suffix",
                bus.channel_suffix, "'' (the station's channels are fixed)")
    weld_joints: dict[str, str] = {}
    for arm_name, arm in scenario.arms.items():
        path = f"arms.{arm_name}"
        require_one_of(f"{path} (arm name)", arm_name, ARM_NAMES)
        _check_pose(f"{path}.base", arm.base)
        require_non_negative(f"{path}.pedestal_width_m", arm.pedestal_width_m)
        as_finite_array(f"{path}.initial_positions_rad", arm.initial_positions_rad,
                        (NUM_ARM_JOINTS,))
        require_one_of(f"{path}.tool", arm.tool, TOOL_KINDS)
        require(arm_name in scenario.model_drivers, f"model_drivers.{arm_name}", None,
                f"the arm's driver (e.g. !IiwaDriver {{control_mode: position_only, "
                f"desired_kp_gains: [400, 400, 400, 400, 400, 400, 400], lcm_status_period: "
                f"{plant.time_step}}})")
        check_driver(f"model_drivers.{arm_name}", scenario.model_drivers[arm_name], arm_name,
                     plant.time_step, scenario.lcm_buses)
        if arm.hold is not None:
            hold = arm.hold
            require_one_of(f"{path}.hold.object_name", hold.object_name, tuple(scenario.bars))
            require_one_of(f"{path}.hold.object_frame", hold.object_frame,
                           ("left_grip", "right_grip"))
            require_one_of(f"{path}.hold.attachment", hold.attachment, HOLD_ATTACHMENTS)
            require(arm.tool == "grip", f"{path}.tool", arm.tool, "'grip' to hold an object")
            if hold.attachment == "weld_joint":
                require(hold.object_name not in weld_joints, f"{path}.hold.attachment",
                        hold.attachment,
                        f"'weld_constraint' ({hold.object_name!r} is already welded by a joint "
                        f"to arm {weld_joints.get(hold.object_name)!r})")
                weld_joints[hold.object_name] = arm_name
            else:
                require(plant.discrete_contact_approximation == "sap",
                        "plant_config.discrete_contact_approximation",
                        plant.discrete_contact_approximation, "'sap' for a weld constraint")

    if scenario.table is not None:
        require_all_positive("table.size_xyz_m", scenario.table.size_xyz_m, (3,))
        _check_pose("table.top_center", scenario.table.top_center)
    for box_name, box in scenario.boxes.items():
        path = f"boxes.{box_name}"
        require_all_positive(f"{path}.size_xyz_m", box.size_xyz_m, (3,))
        require_positive(f"{path}.mass_kg", box.mass_kg)
        require_positive(f"{path}.hydroelastic_modulus_pa", box.hydroelastic_modulus_pa)
        require_non_negative(f"{path}.friction", box.friction)
        _check_pose(f"{path}.pose", box.pose)
    for bar_name, bar in scenario.bars.items():
        path = f"bars.{bar_name}"
        require_positive(f"{path}.length_m", bar.length_m)
        require_positive(f"{path}.radius_m", bar.radius_m)
        require_positive(f"{path}.mass_kg", bar.mass_kg)
        _check_pose(f"{path}.pose", bar.pose)
    for obstacle_name, obstacle in scenario.obstacles.items():
        path = f"obstacles.{obstacle_name}"
        require_one_of(f"{path}.shape", obstacle.shape, OBSTACLE_SHAPES)
        as_finite_array(f"{path}.position_m", obstacle.position_m, (3,))
        if obstacle.shape == "sphere":
            require_positive(f"{path}.radius_m", obstacle.radius_m)
        else:
            require_all_positive(f"{path}.size_xyz_m", obstacle.size_xyz_m, (3,))
    names = [*scenario.arms, *scenario.boxes, *scenario.bars, *scenario.obstacles]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    require(not duplicates, "model names", duplicates, "unique across arms/boxes/bars/obstacles")

    sensor = scenario.sensor
    require_non_negative("sensor.force_noise_std_n", sensor.force_noise_std_n)
    require_non_negative("sensor.torque_noise_std_nm", sensor.torque_noise_std_nm)
    as_finite_array("sensor.force_bias_n", sensor.force_bias_n, (3,))
    as_finite_array("sensor.torque_bias_nm", sensor.torque_bias_nm, (3,))
    rate = require_non_negative("sensor.sample_rate_hz", sensor.sample_rate_hz)
    require(rate <= 1.0 / plant.time_step * (1.0 + 1e-9), "sensor.sample_rate_hz", rate,
            f"<= the plant rate {1.0 / plant.time_step:g} Hz (0 for every step)")
    require_int_at_least("sensor.seed", sensor.seed, 0)
    require(isinstance(sensor.reads_tool_weight, bool), "sensor.reads_tool_weight",
            sensor.reads_tool_weight, "true or false")
    _validate_task(scenario)


def _validate_force_schedule(path: str, schedule: ForceScheduleConfig) -> None:
    require_one_of(f"{path}.variable", schedule.variable, SCHEDULE_VARIABLES)
    require_one_of(f"{path}.interpolation", schedule.interpolation, SCHEDULE_INTERPOLATIONS)
    breaks = schedule.breaks
    steps = np.diff(as_finite_array(f"{path}.breaks", breaks, (None,)))
    require(len(breaks) >= 1, f"{path}.breaks", breaks, "a list of at least 1 number")
    if schedule.variable == "time":
        require(bool(np.all(steps > 0.0)), f"{path}.breaks", breaks, "strictly increasing (s)")
    else:
        require(bool(np.all(steps < 0.0)), f"{path}.breaks", breaks,
                "strictly decreasing (the phase falls from 1 to 0)")
    require(isinstance(schedule.values_n, list) and len(schedule.values_n) == len(breaks),
            f"{path}.values_n", schedule.values_n, f"a list of {len(breaks)} force vectors "
            "(one per break)")
    for index, value in enumerate(schedule.values_n):
        as_finite_array(f"{path}.values_n[{index}]", value, (3,))


def _validate_demonstration(path: str, motion: MotionConfig) -> None:
    """The keys of a recorded demonstration, and its files read and checked."""
    config = motion.demonstration
    files = demonstration_files(config)
    require(bool(files) and all(isinstance(name, str) and name.strip() for name in files),
            f"{path}.file", config.file, "a file path or a list of them")
    require_one_of(f"{path}.frame", config.frame, DEMONSTRATION_FRAMES)
    require_non_negative(f"{path}.smoothing_s", config.smoothing_s)
    require_positive(f"{path}.min_scaling_length_m", config.min_scaling_length_m)
    try:
        demonstrations = motion_demonstrations(motion)
    except DemonstrationError as error:
        raise ValueError(f"{path}.file: {error}") from None
    needed = SAMPLES_PER_KERNEL * int(motion.n_kernels)
    for demonstration in demonstrations:
        if demonstration.t.size < needed:
            raise ValueError(
                f"{path}.file: demonstration {demonstration.source}: too short for the "
                f"kernels: {demonstration.t.size} samples, and motion.n_kernels = "
                f"{motion.n_kernels} needs at least {needed} ({SAMPLES_PER_KERNEL} a kernel)")
    if config.use_orientation:
        without = [d.source for d in demonstrations if d.orientation is None]
        require(not without or len(without) == len(demonstrations), f"{path}.file",
                config.file, "files that all hold orientations or none (none in "
                f"{', '.join(without)}); or use_orientation: false")


def _validate_periodic(arm_path: str, arm_task: ArmTaskConfig) -> None:
    """A periodic motion: one recorded demonstration, none of the discrete motion's goal keys,
    ``duration_s`` agreeing with ``periodic.periods / frequency``, F_d over time (its phase
    wraps), the ILC's P-type update without the noise gain, no orientation coupling."""
    path = f"{arm_path}.motion"
    motion = arm_task.motion
    for key, coupling in (("coupling", arm_task.coupling),
                          ("second_coupling", arm_task.second_coupling)):
        if coupling is not None:
            require(coupling.desired_force.variable == "time",
                    f"{arm_path}.{key}.desired_force.variable", coupling.desired_force.variable,
                    "'time' for a periodic motion (its phase wraps every period)")
    for key, ilc in (("ilc", arm_task.ilc), ("second_ilc", arm_task.second_ilc)):
        if ilc is None:
            continue
        require(ilc.update == "error", f"{arm_path}.{key}.update", ilc.update,
                "'error' for a periodic motion (PeriodicILCMemory is P-type)")
        require(not ilc.noise_gain, f"{arm_path}.{key}.noise_gain", ilc.noise_gain,
                "false for a periodic motion (PeriodicILCMemory has no noise gain)")
    require(not arm_task.ilc.compensate_tool_inertia, f"{arm_path}.ilc.compensate_tool_inertia",
            arm_task.ilc.compensate_tool_inertia, "false for a periodic motion")
    require(not arm_task.orientation_coupling.enabled,
            f"{arm_path}.orientation_coupling.enabled", arm_task.orientation_coupling.enabled,
            "false for a periodic motion (no periodic pose DMP on the station yet)")
    require(isinstance(motion.demonstration, DemonstrationConfig)
            and len(demonstration_files(motion.demonstration)) == 1,
            f"{path}.demonstration", motion.demonstration,
            "one recorded file ({file: PATH}) for a periodic motion (motion.periodic)")
    for name in ("goal_m", "displacement_m", "via_m", "goal_schedule"):
        require(getattr(motion, name) is None, f"{path}.{name}", getattr(motion, name),
                "left out for a periodic motion (it has an anchor, the demonstration's centre "
                "moved onto the arm's start, not a goal)")
    duration = periods_duration_s(path, motion)
    require(is_number(motion.duration_s)
            and abs(float(motion.duration_s) - duration) <= 1e-9 * duration,
            f"{path}.duration_s", motion.duration_s,
            f"left out or periodic.periods / frequency = {duration:.9g} s for a periodic motion")


def _validate_goal_schedule(path: str, schedule: GoalScheduleConfig, duration_s: float) -> None:
    times = as_finite_array(f"{path}.times_s", schedule.times_s, (None,))
    require(times.size >= 1 and bool(np.all(np.diff(times) > 0.0)) and times[0] > 0.0,
            f"{path}.times_s", schedule.times_s, "a strictly increasing list of times > 0 (s)")
    require(float(times[-1]) < duration_s, f"{path}.times_s", schedule.times_s,
            f"times before the motion's end (motion.duration_s = {duration_s:g} s)")
    require(isinstance(schedule.goals_m, list) and len(schedule.goals_m) == times.size,
            f"{path}.goals_m", schedule.goals_m, f"a list of {times.size} goals [x, y, z] (m), "
            "one per time")
    for index, goal in enumerate(schedule.goals_m):
        as_finite_array(f"{path}.goals_m[{index}]", goal, (3,))


def _validate_coupling(scenario: Scenario, arm_name: str, cpath: str,
                       coupling: CouplingConfig) -> str:
    """Check one coupling of the arm ``arm_name`` (at the key path ``cpath``); returns its
    mode."""
    mode = require_one_of(f"{cpath}.mode", coupling.mode, COUPLING_MODES)
    axes = coupling.coupled_axes
    require(isinstance(axes, list) and len(axes) == 3
            and all(isinstance(v, bool) for v in axes),
            f"{cpath}.coupled_axes", axes, "a list of 3 booleans [x, y, z]")
    require_one_of(f"{cpath}.level", coupling.level, FORCE_COUPLING_LEVELS)
    if mode == "none":
        require_non_negative(f"{cpath}.c", coupling.c)
    else:
        require_positive(f"{cpath}.c", coupling.c)
        require(any(axes), f"{cpath}.coupled_axes", axes,
                f"at least one true axis for mode {mode!r}")
    require_non_negative(f"{cpath}.c2", coupling.c2)
    require_in_unit_interval(f"{cpath}.leader_follower", coupling.leader_follower)
    as_finite_array(f"{cpath}.desired_distance_m", coupling.desired_distance_m, (3,))
    _validate_force_schedule(f"{cpath}.desired_force", coupling.desired_force)
    if mode == "virtual_spring":
        require_positive(f"{cpath}.stiffness_n_per_m", coupling.stiffness_n_per_m)
        others = [name for name in scenario.arms if name != arm_name]
        require(bool(others), f"{cpath}.mode", mode,
                "used with two arms (the spring joins this tool to the other arm's)")
        other_task = scenario.task.arms.get(others[0])
        other = None if other_task is None else spring_coupling(other_task)
        if other is not None:
            key = "coupling" if other is other_task.coupling else "second_coupling"
            opath = f"task.arms.{others[0]}.{key}"
            require(np.allclose(other.desired_distance_m,
                                -np.asarray(coupling.desired_distance_m, float)),
                    f"{opath}.desired_distance_m", other.desired_distance_m,
                    f"minus {cpath}.desired_distance_m = "
                    f"{[0.0 - float(v) for v in coupling.desired_distance_m]} (Eq. 15: one "
                    "spring seen from both sides)")
            require(float(other.stiffness_n_per_m) == float(coupling.stiffness_n_per_m),
                    f"{opath}.stiffness_n_per_m", other.stiffness_n_per_m,
                    f"equal to {cpath}.stiffness_n_per_m = {coupling.stiffness_n_per_m}")
            require(list(other.coupled_axes) == list(axes), f"{opath}.coupled_axes",
                    other.coupled_axes, f"equal to {cpath}.coupled_axes = {axes}")
    else:
        require_non_negative(f"{cpath}.stiffness_n_per_m", coupling.stiffness_n_per_m)
    if mode == "measured_force":
        require(scenario.arms[arm_name].hold is not None, f"{cpath}.mode", mode,
                f"used by an arm that holds an object (arms.{arm_name}.hold)")
    return mode


def _validate_ilc(scenario: Scenario, ipath: str, ilc: ILCConfig, cpath: str, mode: str) -> None:
    """Check the ILC settings at the key path ``ipath`` of the coupling at ``cpath`` (of mode
    ``mode``)."""
    if ilc.enabled:
        require(mode != "none", f"{ipath}.enabled", ilc.enabled,
                f"false while {cpath}.mode is 'none' (there is no coupling to learn)")
    require_in_half_open_unit(f"{ipath}.q", ilc.q)
    require_positive(f"{ipath}.l", ilc.l)
    require_int_at_least(f"{ipath}.n_kernels", ilc.n_kernels, 2)
    require_one_of(f"{ipath}.update", ilc.update, ILC_UPDATES)
    require(is_number(ilc.q_filter_hz)
            and 0.0 <= float(ilc.q_filter_hz) < 0.5 * float(scenario.controller_rate_hz),
            f"{ipath}.q_filter_hz", ilc.q_filter_hz,
            f"a number in [0, {0.5 * float(scenario.controller_rate_hz):g}) Hz (0: no Q "
            f"filter; below half the controller rate)")
    require(ilc.lead_samples is None, f"{ipath}.lead_samples", ilc.lead_samples,
            f"unset (deprecated: {ipath}.lead_s holds the lead, in s; load_scenario "
            "reads an old lead_samples as lead_s)")
    lead_s = require_non_negative(f"{ipath}.lead_s", ilc.lead_s)
    samples = ilc_lead_samples(ilc, scenario.controller_rate_hz)
    require(samples == 1 or ilc.update == "error", f"{ipath}.lead_s", lead_s,
            f"at most one sample (below {1.5 / scenario.controller_rate_hz:g} s) with "
            f"{ipath}.update {ilc.update!r} (a lead shifts the error of update 'error'; this "
            f"one is {samples} samples at controller_rate_hz "
            f"{scenario.controller_rate_hz:g})")
    require(isinstance(ilc.noise_gain, bool), f"{ipath}.noise_gain", ilc.noise_gain,
            "true or false")
    require(isinstance(ilc.compensate_tool_inertia, bool),
            f"{ipath}.compensate_tool_inertia", ilc.compensate_tool_inertia, "true or false")
    require(not ilc.compensate_tool_inertia or mode == "environment",
            f"{ipath}.compensate_tool_inertia", ilc.compensate_tool_inertia,
            f"false unless {cpath}.mode is 'environment' (the wrist reading's force; got "
            f"{mode!r})")


def _validate_task(scenario: Scenario) -> None:
    task = scenario.task
    require_non_negative("task.settle_time_s", task.settle_time_s)
    tare_s = require_non_negative("task.tare_s", task.tare_s)
    if tare_s > 0.0:
        require(tare_s * scenario.controller_rate_hz >= 1.0 - 1e-9, "task.tare_s", tare_s,
                f"0 (no tare) or at least one controller period "
                f"({1.0 / scenario.controller_rate_hz:g} s)")
    require_positive("task.safety.max_force_n", task.safety.max_force_n)
    require_positive("task.safety.max_joint_tracking_error_rad",
                     task.safety.max_joint_tracking_error_rad)
    require_positive("task.safety.max_ik_error_m", task.safety.max_ik_error_m)
    require(isinstance(task.analysis, str), "task.analysis", task.analysis,
            "a string (an analysis name; coupled_dmp.experiments checks it before a run)")
    if not task.arms:
        return
    plant_rate = 1.0 / scenario.plant_config.time_step
    require(scenario.controller_rate_hz <= plant_rate * (1.0 + 1e-9), "controller_rate_hz",
            scenario.controller_rate_hz, f"<= the plant rate {plant_rate:g} Hz")
    for arm_name, arm_task in task.arms.items():
        path = f"task.arms.{arm_name}"
        require_one_of(f"{path} (arm name)", arm_name, tuple(scenario.arms))
        motion = arm_task.motion
        for name in ("start_m", "goal_m", "displacement_m", "orientation_rpy_deg"):
            value = getattr(motion, name)
            if value is not None:
                as_finite_array(f"{path}.motion.{name}", value, (3,))
        recorded = isinstance(motion.demonstration, DemonstrationConfig)
        if motion.periodic is not None:
            _validate_periodic(path, arm_task)
        require(recorded or motion.periodic is not None
                or (motion.goal_m is None) != (motion.displacement_m is None),
                f"{path}.motion.goal_m/displacement_m",
                {"goal_m": motion.goal_m, "displacement_m": motion.displacement_m},
                "exactly one of the two given")
        require(not recorded or motion.goal_m is None or motion.displacement_m is None,
                f"{path}.motion.goal_m/displacement_m",
                {"goal_m": motion.goal_m, "displacement_m": motion.displacement_m},
                "at most one of the two given (neither: the demonstration's own goal)")
        require_positive(f"{path}.motion.duration_s", motion.duration_s)
        if motion.via_m is not None:
            as_finite_array(f"{path}.motion.via_m", motion.via_m, (3,))
            via_time = motion.via_time_s
            require(is_number(via_time) and 0.0 < float(via_time) < float(motion.duration_s),
                    f"{path}.motion.via_time_s", via_time,
                    f"a time in (0, motion.duration_s = {motion.duration_s}) s with via_m")
        require_int_at_least(f"{path}.motion.n_kernels", motion.n_kernels, 2)
        if recorded:
            require(motion.via_m is None, f"{path}.motion.via_m", motion.via_m,
                    "left out with a recorded demonstration (a via point shapes a minimum-jerk "
                    "one)")
            _validate_demonstration(f"{path}.motion.demonstration", motion)
        else:
            require_one_of(f"{path}.motion.demonstration", motion.demonstration,
                           DEMONSTRATIONS)
        if motion.goal_schedule is not None:
            _validate_goal_schedule(f"{path}.motion.goal_schedule", motion.goal_schedule,
                                    float(motion.duration_s))
        for name in ("alpha_z", "beta_z", "alpha_x"):
            require_positive(f"{path}.motion.{name}", getattr(motion, name))

        cpath = f"{path}.coupling"
        mode = _validate_coupling(scenario, arm_name, cpath, arm_task.coupling)
        second = arm_task.second_coupling
        if second is not None:
            spath = f"{path}.second_coupling"
            second_mode = _validate_coupling(scenario, arm_name, spath, second)
            require(second_mode != "none", f"{spath}.mode", second_mode,
                    f"a coupling mode other than 'none' (or leave {spath} out)")
            require(mode != "none", f"{cpath}.mode", mode,
                    f"a coupling mode other than 'none' while {spath} is given (the first "
                    "coupling is the arm's main one)")
            shared = [axis for axis, first_axis, second_axis in
                      zip("xyz", arm_task.coupling.coupled_axes, second.coupled_axes)
                      if first_axis and second_axis]
            require(not shared, f"{spath}.coupled_axes", second.coupled_axes,
                    f"no axis shared with {cpath}.coupled_axes = "
                    f"{arm_task.coupling.coupled_axes} (both couple {', '.join(shared)})")
            require(not (mode == "virtual_spring" and second_mode == "virtual_spring"),
                    f"{spath}.mode", second_mode,
                    f"not a second 'virtual_spring' ({cpath} is the spring to the other arm)")

        _validate_ilc(scenario, f"{path}.ilc", arm_task.ilc, cpath, mode)
        if arm_task.second_ilc is not None:
            spath = f"{path}.second_ilc"
            require(arm_task.second_coupling is not None, spath, "given",
                    f"left out unless {path}.second_coupling is given (it learns that coupling)")
            _validate_ilc(scenario, spath, arm_task.second_ilc, f"{path}.second_coupling",
                          arm_task.second_coupling.mode)
            require(not arm_task.second_ilc.compensate_tool_inertia,
                    f"{spath}.compensate_tool_inertia", arm_task.second_ilc.compensate_tool_inertia,
                    "false (the tool's inertia is added back to the first coupling's error only)")

        rotation = arm_task.orientation_coupling
        rpath = f"{path}.orientation_coupling"
        raxes = rotation.coupled_axes
        require(isinstance(raxes, list) and len(raxes) == 3
                and all(isinstance(v, bool) for v in raxes),
                f"{rpath}.coupled_axes", raxes, "a list of 3 booleans [x, y, z]")
        require_one_of(f"{rpath}.level", rotation.level, FORCE_COUPLING_LEVELS)
        require_non_negative(f"{rpath}.c2", rotation.c2)
        as_finite_array(f"{rpath}.desired_torque_nm", rotation.desired_torque_nm, (3,))
        require_non_negative(f"{rpath}.stiffness_nm_per_rad", rotation.stiffness_nm_per_rad)
        if rotation.enabled:
            require_positive(f"{rpath}.c", rotation.c)
            require(any(raxes), f"{rpath}.coupled_axes", raxes,
                    "at least one true axis when enabled")
        else:
            require_non_negative(f"{rpath}.c", rotation.c)
        if rotation.learn:
            require(bool(rotation.enabled), f"{rpath}.learn", rotation.learn,
                    f"false while {rpath}.enabled is false (there is no coupling to learn)")

        avoidance = arm_task.obstacle_avoidance
        opath = f"{path}.obstacle_avoidance"
        for name in ("gamma", "beta", "distance_decay_per_m"):
            require_non_negative(f"{opath}.{name}", getattr(avoidance, name))
        require_one_of(f"{opath}.distance_from", avoidance.distance_from, AVOIDANCE_DISTANCES)
        require(isinstance(avoidance.obstacles, list), f"{opath}.obstacles", avoidance.obstacles,
                "a list of obstacle names")
        for index, name in enumerate(avoidance.obstacles):
            require_one_of(f"{opath}.obstacles[{index}]", name, tuple(scenario.obstacles))
        if avoidance.enabled:
            require(bool(scenario.obstacles), f"{opath}.enabled", avoidance.enabled,
                    "false in a scenario without obstacles")
