# Named scenarios of the coupled-dmp station; load one with station.scenario.load_scenario(name).
# Layout (docs/station_layout.md): arm bases on 0.9 m pedestals at x = 0, y = +-0.4 m (left is
# +y), facing +x; the work area is x 0.5-0.7 m, z 0.9-1.4 m. Initial joint positions come from
# `python -m station.layout` (Drake IK, tool_tip at the pose named in each comment).
# Keys starting with "_" are YAML anchors for reuse, not scenarios.

_arm: &arm
  pedestal_width_m: 0.3
  tool: pad

# Each arm's joint servo: Drake's SimIiwaDriver (station/scenario/drivers.py), kp 400 /s^2 (kd = 2 sqrt(kp)
# = 40 /s, ki = 1 /s^3), its interpolator every plant step.
_driver: &driver !IiwaDriver
  control_mode: position_only
  desired_kp_gains: [400, 400, 400, 400, 400, 400, 400]
  lcm_status_period: 0.001

_both_drivers: &both_drivers
  left: *driver
  right: *driver

_left_base: &left_base
  xyz_m: [0.0, 0.4, 0.9]
  rpy_deg: [0.0, 0.0, 0.0]

_right_base: &right_base
  xyz_m: [0.0, -0.4, 0.9]
  rpy_deg: [0.0, 0.0, 0.0]

_table: &table
  size_xyz_m: [0.6, 1.2, 0.05]
  top_center: {xyz_m: [0.6, 0.0, 0.88], rpy_deg: [0.0, 0.0, 0.0]}

# Both arms, pads pointing down at (0.6, +-0.4, 1.2) m, nothing else.
free-air: &free_air
  description: "station only: both arms, pads down at (0.6, +-0.4, 1.2) m, nothing else"
  model_drivers: *both_drivers
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [0.000002, 0.635068, -0.000000, -1.436703, 0.000000, 1.069833, 0.000002]
    right:
      <<: *arm
      base: *right_base
      initial_positions_rad: [0.000002, 0.635068, -0.000000, -1.436703, 0.000000, 1.069833, 0.000002]

# The left arm's pad pointing down at (0.6, 0.4, 1.35) m, 0.27 m above the soft box's top face
# (1.08 m, as in the paper) on the table. The box is only pressed, so it is welded in place
# (fixed: true): no box-table contact to compute.
press-box: &press_box
  description: "station only: the left pad 0.27 m above the soft box on the table (top face 1.08 m)"
  model_drivers: {left: *driver}
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [-0.000002, 0.513062, -0.000000, -1.233448, 0.000000, 1.395072, -0.000002]
  table: *table
  boxes:
    box:
      size_xyz_m: [0.3, 0.3, 0.2]
      mass_kg: 1.0
      hydroelastic_modulus_pa: 1.0e+6
      friction: 0.9
      pose: {xyz_m: [0.6, 0.4, 0.98], rpy_deg: [0.0, 0.0, 0.0]}
      fixed: true

# Both arms' grips pointing down, holding a 0.86 m bar along y at (0.6, 0, 1.2) m: a weld joint to
# the left grip and a SAP weld constraint to the right one (grips at y = +-0.4 m).
hold-bar:
  description: "station only: both grips holding a 0.86 m bar along y at (0.6, 0, 1.2) m"
  model_drivers: *both_drivers
  arms:
    left:
      <<: *arm
      base: *left_base
      tool: grip
      initial_positions_rad: [0.000002, 0.652837, 0.000000, -1.449172, 0.000000, 1.039595, 0.000002]
      hold: {object_name: bar, object_frame: left_grip, attachment: weld_joint}
    right:
      <<: *arm
      base: *right_base
      tool: grip
      initial_positions_rad: [0.000002, 0.652837, 0.000000, -1.449172, 0.000000, 1.039595, 0.000002]
      hold: {object_name: bar, object_frame: right_grip, attachment: weld_constraint}
  bars:
    bar:
      length_m: 0.86
      radius_m: 0.02
      mass_kg: 1.0
      pose: {xyz_m: [0.6, 0.0, 1.2], rpy_deg: [0.0, 0.0, 0.0]}

# Both pads facing each other (left pad towards -y), 1 cm from the side faces of the soft box, at
# the box's centre height: the start of a two-arm box lift. The stand under the box is narrower
# than the press-box table (0.4 m along y) so that the wrists, beside the box and only 0.1 m above
# the stand's top, clear it by 6 cm.
squeeze-box:
  description: "station only: both pads facing each other 1 cm from the sides of a free soft box"
  model_drivers: *both_drivers
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [0.589504, 1.884419, -1.254781, -1.258742, -0.124381, 0.875947, 2.082376]
    right:
      <<: *arm
      base: *right_base
      initial_positions_rad: [-0.589504, 1.884419, 1.254781, -1.258742, 0.124381, 0.875947, -2.082376]
  table:
    size_xyz_m: [0.6, 0.4, 0.05]
    top_center: {xyz_m: [0.6, 0.0, 0.88], rpy_deg: [0.0, 0.0, 0.0]}
  boxes:
    box:
      size_xyz_m: [0.3, 0.3, 0.2]
      mass_kg: 1.0
      hydroelastic_modulus_pa: 1.0e+6
      friction: 0.9
      pose: {xyz_m: [0.6, 0.0, 0.98], rpy_deg: [0.0, 0.0, 0.0]}

# ------------------------------------------------------------------------------------------------
# Tasks (station/runs/harness.py runs their epochs: coupled-dmp run NAME --epochs N --out DIR).

# The press-box station with a 3 s motion of the pad from 1.35 m down to 1.07 m, 1 cm below the
# box's top face (1.08 m): force coupling on z with F_d = 0, learned over epochs (a short Fig. 3).
# The pad meets the box at ~3 cm/s. stiffness_n_per_m is the box's, 4.25e4 N/m under the pad
# (tools/measure_box_stiffness.py); the arm (5.5e3 N/m at the pad, tools/arm_stiffness.py) is in
# series with it. c = 0.008 m/N: the check with the arm in the loop (station/loop/force_loop.py) gives
# the force loop a damping ratio of 0.16 at 33 Hz; c = 0.01 gave 0.07, below the 0.1 it asks for,
# and the loop is unstable from c = 0.0122 m/N.
# ILC: Q = 1 with a 1 Hz zero-phase Q filter (controllers/ilc.py). With the paper's scalar
# Q = 0.99 every epoch from the fourth on struck the box at about 2.5 s (20-35 ms above 1 N), the
# learned term grew at the strike, the strike came a little earlier each epoch and its peak
# wandered between 7 and 22 N over 30 epochs (bench/long_learning.py). The filter stops the
# learning at the strike's own frequencies: the strike comes later and shorter each epoch, and
# its peak falls more slowly (20.9 N at epoch 10) but keeps falling (13.7-17.3 N in epochs 21-30).
contact-short:
  <<: *press_box
  description: "left pad 1.35 -> 1.07 m in 3 s onto the stiff box (top 1.08 m), F_d = 0, ILC on z (Q filter 1 Hz)"
  controller_rate_hz: 200
  task:
    settle_time_s: 0.5
    arms:
      left:
        motion: {displacement_m: [0.0, 0.0, -0.28], duration_s: 3.0}
        coupling:
          mode: environment
          coupled_axes: [false, false, true]
          c: 0.008
          level: velocity
          stiffness_n_per_m: 42500
        ilc: {enabled: true, q: 1.0, q_filter_hz: 1.0}

_spring_left: &spring_left
  mode: virtual_spring
  coupled_axes: [true, false, true]
  c: 0.05
  level: velocity
  leader_follower: 1.0
  stiffness_n_per_m: 200
  desired_distance_m: [0.0, 0.8, 0.0]

_spring_right: &spring_right
  <<: *spring_left
  desired_distance_m: [0.0, -0.8, 0.0]

_spring_motion_left: &spring_motion_left {displacement_m: [0.05, 0.0, 0.12], duration_s: 3.0}
_spring_motion_right: &spring_motion_right {displacement_m: [0.0, 0.0, 0.04], duration_s: 3.0}

# The free-air arms (pads down at (0.6, +-0.4, 1.2) m) on different 3 s motions, the left one
# ending 5 cm further forward and 8 cm higher than the right; a virtual spring (Eq. 14, k =
# 200 N/m) between the measured tool positions holds them at d_d = left - right = (0, 0.8, 0) m
# in x and z, both arms adapting (lf = 1, 1), learned over epochs (a short Fig. 7).
bimanual-spring-short:
  <<: *free_air
  description: "pads up in 3 s to goals 5 / 8 cm apart in x / z, virtual spring to d_d = (0, 0.8, 0) m, lf (1, 1), ILC"
  controller_rate_hz: 200
  task:
    settle_time_s: 0.5
    arms:
      left:
        motion: *spring_motion_left
        coupling: *spring_left
        ilc: {enabled: true}
      right:
        motion: *spring_motion_right
        coupling: *spring_right
        ilc: {enabled: true}

# As bimanual-spring-short with lf = (0, 1): the left arm leads (its path never changes), the
# right one follows it to d_d.
bimanual-spring-short-leader:
  <<: *free_air
  description: "as bimanual-spring-short with lf (0, 1): the left arm leads, the right follows"
  controller_rate_hz: 200
  task:
    settle_time_s: 0.5
    arms:
      left:
        motion: *spring_motion_left
        coupling: {<<: *spring_left, leader_follower: 0.0}
        ilc: {enabled: true}
      right:
        motion: *spring_motion_right
        coupling: *spring_right
        ilc: {enabled: true}

# ------------------------------------------------------------------------------------------------
# Bimanual box lift (Sec. IV-B, Figs. 6-7): the squeeze-box station (pads 1 cm from the sides of
# the free soft box on its 0.4 m stand), the box held by friction only. Each DMP first closes its
# pad 2 cm inward in 1 s (1 cm past the box face: ~31-37 N squeeze) and holds it there (via_m), then
# moves forward-upward in 5 s; the original goals differ as the paper's: the left hand's ends
# 0.2 m higher and 0.14 m further forward than the right's (left +0.16 x, +0.25 z; right +0.02 x,
# +0.05 z). Virtual spring (Eq. 14) on the measured tool positions in x and z, d_d = 0 there
# (the y entry of d_d is unused: y is not coupled), both arms adapting (lf 1, 1), ILC; 5 epochs.
# k = 200 N/m, c = 0.16 m/N: c k = 32 m, sampled loop gain 2 c k dt / tau = 0.05 (check_gains
# bound 2); even in epoch 1 the feedback c e shrinks the 0.2 m height difference to ~3 cm, as the
# steady state beta_z / (beta_z + 2 c k) = 0.16 predicts, and the box is kept (analysis "lift").
_lift_spring_left: &lift_spring_left
  mode: virtual_spring
  coupled_axes: [true, false, true]
  c: 0.16
  level: velocity
  leader_follower: 1.0
  stiffness_n_per_m: 200
  desired_distance_m: [0.0, 0.28, 0.0]

bimanual-lift:
  description: "squeeze the free box, lift it forward-upward to goals 0.14 / 0.2 m apart in x / z, virtual spring d_d = 0 in x, z, lf (1, 1), ILC"
  model_drivers: *both_drivers
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [0.589504, 1.884419, -1.254781, -1.258742, -0.124381, 0.875947, 2.082376]
    right:
      <<: *arm
      base: *right_base
      initial_positions_rad: [-0.589504, 1.884419, 1.254781, -1.258742, 0.124381, 0.875947, -2.082376]
  table:
    size_xyz_m: [0.6, 0.4, 0.05]
    top_center: {xyz_m: [0.6, 0.0, 0.88], rpy_deg: [0.0, 0.0, 0.0]}
  boxes:
    box:
      size_xyz_m: [0.3, 0.3, 0.2]
      mass_kg: 1.0
      hydroelastic_modulus_pa: 1.0e+6
      friction: 0.9
      pose: {xyz_m: [0.6, 0.0, 0.98], rpy_deg: [0.0, 0.0, 0.0]}
  controller_rate_hz: 200
  task:
    settle_time_s: 1.0
    analysis: lift
    arms:
      left:
        motion: {via_m: [0.6, 0.14, 0.98], via_time_s: 1.0, goal_m: [0.76, 0.14, 1.23], duration_s: 6.0, n_kernels: 50}
        coupling: *lift_spring_left
        ilc: {enabled: true}
      right:
        motion: {via_m: [0.6, -0.14, 0.98], via_time_s: 1.0, goal_m: [0.62, -0.14, 1.03], duration_s: 6.0, n_kernels: 50}
        coupling: {<<: *lift_spring_left, desired_distance_m: [0.0, -0.28, 0.0]}
        ilc: {enabled: true}

# ------------------------------------------------------------------------------------------------
# Bimanual carry with obstacle avoidance (Sec. IV-C, Figs. 8-10; analysis: experiments/carry.py).
# Both grips hold the 0.86 m bar as in hold-bar (a weld joint to the left grip, a SAP weld
# constraint to the right one, so the force along the bar is real and both wrists measure it),
# but point forward (+x, rpy (0, 90, 0) deg): with the grips pointing down, the links above the
# tool tip would sweep through the obstacle's height after the tip had passed it and its
# avoidance (which steers the tool tip's path) had ended; pointing forward, the links trail
# behind the tip at its own height. Both tips start at (0.7, +-0.4, 0.75) m (joints from
# station.layout.solve_tool_ik at that pose) and move straight up 0.5 m in 20 s, so the follower
# meets its obstacle (z = 0.9 m) before the leader meets its own (z = 1.0 m), as in Fig. 9.
# The left arm leads (lf = 0) and steers around the ball at (0.7, 0.45, 1.0) m (radius 0.04 m;
# the paper gives no size) with the acceleration-level term of the paper's [16]. Its gains are
# not the usual gamma = 1000 s, beta = 20/pi: over a 20 s motion those deflect the tip by 2 mm
# (the term enters tau zdot, tau^2 = 400) and act mostly well before the obstacle; gamma = 2e4 s,
# beta = 2 /rad and a spatial decay of 10 /m deflect it 6.8 cm towards the other arm where it
# passes the ball (epoch 1). The decay is measured from the ball to the nearest point of the
# arm, the grip and the bar (distance_from: nearest_geometry, the default; docs/control_loop.md):
# from the tip alone the deflection was 5 cm, and with the ball 3 cm nearer the bar touched it. The right arm follows through the force it measures along the bar (world y;
# x and z are not coupled: z carries the bar's weight, and in the second scenario a coupled x
# would pull the follower back towards its own obstacle), at the velocity level (Eq. 9),
# c = 0.004 m/N, learned by ILC (Q = 0.99, L = 1); k = 4180 N/m is the stiffness between the two
# commanded grip positions and the bar's axial force, fitted over a first run (94 N at 22 mm of
# commanded shortening). c k = 17 /s, as with the softer arm model before Drake's rotor inertia
# (c = 0.01 m/N, k = 1700 N/m): c = 0.01 on this arm drives the 3 s carry of the tests unstable.
_carry_station: &carry_station
  controller_rate_hz: 100
  model_drivers: *both_drivers
  arms:
    left:
      <<: *arm
      base: *left_base
      tool: grip
      initial_positions_rad: [0.000002, 1.872607, 0.000001, -0.995631, 0.000001, -1.297412, 0.000000]
      hold: {object_name: bar, object_frame: left_grip, attachment: weld_joint}
    right:
      <<: *arm
      base: *right_base
      tool: grip
      initial_positions_rad: [0.000002, 1.872607, 0.000001, -0.995631, 0.000001, -1.297412, 0.000000]
      hold: {object_name: bar, object_frame: right_grip, attachment: weld_constraint}
  bars:
    bar:
      length_m: 0.86
      radius_m: 0.02
      mass_kg: 1.0
      pose: {xyz_m: [0.7, 0.0, 0.75], rpy_deg: [0.0, 0.0, 0.0]}

_carry_motion: &carry_motion {displacement_m: [0.0, 0.0, 0.5], duration_s: 20.0}
_carry_avoidance: &carry_avoidance {enabled: true, gamma: 20000, beta: 2.0, distance_decay_per_m: 10.0}
_carry_coupling: &carry_coupling
  mode: measured_force
  coupled_axes: [false, true, false]
  c: 0.004
  level: velocity
  leader_follower: 1.0
  stiffness_n_per_m: 4180
_carry_leader: &carry_leader
  motion: *carry_motion
  coupling: {<<: *carry_coupling, leader_follower: 0.0}
  obstacle_avoidance: {<<: *carry_avoidance, obstacles: [ball]}

# Fig. 8: only the leader meets an obstacle; 7 epochs in the paper.
bimanual-carry:
  <<: *carry_station
  description: "carry a bar up 0.5 m in 20 s; the left arm leads around a ball, the right follows the force along the bar, ILC"
  obstacles:
    ball: {shape: sphere, position_m: [0.7, 0.45, 1.0], radius_m: 0.04}
  task:
    analysis: carry
    settle_time_s: 1.0
    arms:
      left: *carry_leader
      right:
        motion: *carry_motion
        coupling: *carry_coupling
        ilc: {enabled: true}

# Fig. 10: the follower also steers around a ball 5 cm in front of its path at (0.75, -0.4,
# 0.9) m (the paper's "pink foam"; radius 0.04 m), to -x, which turns the bar about the vertical.
# ILC Q = 1: the follower learns its world-y force error down to 0.01 N RMS by epoch 18 (0.007 N at
# 30), but the bar turns (2.2 deg about z) and the detour bends it with +-48 N in x at the grips,
# whose part along the bar, 1.9 N, the y coupling cannot see: the true bar force settles at
# 1.93 N (epoch 30; 1.80 N at epoch 7). With Q = 0.99 the y force kept a residual that happened
# to cancel part of it (0.60 N at epoch 7) and the bar force then crept up to 0.845 N over 30
# epochs, 1.41x its best (bench/long_learning.py).
bimanual-carry-two-obstacles:
  <<: *carry_station
  description: "as bimanual-carry, and the follower steers around a ball in front of it (-x): the bar turns about z"
  obstacles:
    ball: {shape: sphere, position_m: [0.7, 0.45, 1.0], radius_m: 0.04}
    foam: {shape: sphere, position_m: [0.75, -0.4, 0.9], radius_m: 0.04}
  task:
    analysis: carry
    settle_time_s: 1.0
    arms:
      left: *carry_leader
      right:
        motion: *carry_motion
        coupling: *carry_coupling
        ilc: {enabled: true, q: 1.0}
        obstacle_avoidance: {<<: *carry_avoidance, obstacles: [foam]}

# Beyond the paper: the two-obstacle carry with both grips' orientation about the vertical axis
# coupled to the torque each wrist measures about world z, and learned by ILC beside the follower's
# bar-axis force coupling. The bar is held rigidly at both ends, so its yaw is set by both grips:
# the follower's detour in -x asks the bar to turn (about 2.8 deg), and with the grips holding
# their orientation the bar is bent between them (21.6 N m about z). Both arms therefore comply;
# the leader still leads in position (lf = 0 there). c = 0.031 rad/(N m); stiffness_nm_per_rad:
# 21.6 N m at 2.43 deg between the grips' commanded and measured yaw, about 510 N m/rad, for the
# gain check only. c k_rot = 16 /s, as with the softer arm model before Drake's rotor inertia
# (c = 0.15 rad/(N m), k_rot = 105 N m/rad).
_carry_yaw: &carry_yaw
  enabled: true
  coupled_axes: [false, false, true]
  c: 0.031
  level: velocity
  stiffness_nm_per_rad: 510.0
  learn: true

bimanual-carry-two-obstacles-torque:
  <<: *carry_station
  description: "as bimanual-carry-two-obstacles, with both grips' yaw coupled to the measured torque about z and learned"
  obstacles:
    ball: {shape: sphere, position_m: [0.7, 0.45, 1.0], radius_m: 0.04}
    foam: {shape: sphere, position_m: [0.75, -0.4, 0.9], radius_m: 0.04}
  task:
    analysis: carry
    settle_time_s: 1.0
    arms:
      left:
        <<: *carry_leader
        orientation_coupling: *carry_yaw
      right:
        motion: *carry_motion
        coupling: *carry_coupling
        ilc: {enabled: true}
        obstacle_avoidance: {<<: *carry_avoidance, obstacles: [foam]}
        orientation_coupling: *carry_yaw

# ------------------------------------------------------------------------------------------------
# Section IV-A, contact with the environment (experiments/contact.py: contact metrics per
# epoch, Figs. 3 and 5 from a result folder with `coupled-dmp plot DIR`).
#
# The press-box station with the paper's motion: the left pad, pointing down, on a minimum-jerk
# path from 1.35 m to 1.0 m in 15 s; uncoupled, it reaches the box's top face (1.08 m) at 9.81 s
# at 3.6 cm/s. The DMP is coupled to the measured wrist force on z from the first epoch on, at the
# velocity level (Eq. 9), with the paper's gains c = 0.5 m/N, Q = 0.99, L = 1, at 200 Hz
# (contact-box learns with Q = 1 and a 1 Hz Q filter instead, for the sensor's noise).
# Changes from the paper's set-up, and why:
# - The box is softer than press-box's: modulus 2.27e4 Pa instead of 1e6 Pa, about 1.0e3 N/m at
#   the pad instead of 4.25e4 N/m (same size, top face still at 1.08 m), a soft cardboard box like
#   the 1000 N/m box of NOTES' 1-DOF simulation. On the stiff box the loop with c = 0.5 never
#   settled (measured on the arm model before Drake's rotor inertia): the pad bounced (force
#   spikes of 65-127 N, each lifting the DMP by millimetres
#   through c F, the pad leaving the box and the attractor bringing it back) at 200, 500 and
#   1000 Hz alike, and with c = 0.1 at 200 Hz too. The check with the arm in the loop
#   (station/loop/force_loop.py) refuses these: on the stiff box it accepts c up to 0.046 m/N at 200
#   Hz (contact-box-stiff). With the soft box and c = 0.5 the force settles at 200 Hz (damping
#   ratio 0.25 at 47 Hz; unstable from c = 0.99); 500 Hz and 1 kHz gave the same forces at 3-5x
#   the wall time.
# - The box is frictionless. The hydroelastic box is a pressure field fixed to the box, so the pad,
#   sunk 4 mm into it at 4 N, slides up and down along the walls of its own dent, and friction
#   there (about 0.3 N at mu 0.9) is a Coulomb relay on the pad's vertical speed. With it the
#   force rang at 33.4 Hz (0.25-0.34 N standard deviation) whatever c was; on a real box the dent's
#   walls move with the pad. A press loads the pad's face along its normal only, so its friction
#   does nothing else here. docs/contact_oscillation.md has the measurements.
# - settle_time_s: 1 s after the 15 s motion (the contact phase runs from 9.81 to 16 s).
# Level: velocity; velocity_acceleration with c2 = 3 s gave the same peak forces (within 2 %
# over 3 epochs), so the simpler scheme is kept. stiffness_n_per_m: the box's, 1.0e3 N/m under
# the pad, for the gain checks (the arm-aware one puts the arm in series).
_soft_box: &soft_box
  size_xyz_m: [0.3, 0.3, 0.2]
  mass_kg: 1.0
  hydroelastic_modulus_pa: 2.27e+4
  friction: 0.0
  pose: {xyz_m: [0.6, 0.4, 0.98], rpy_deg: [0.0, 0.0, 0.0]}
  fixed: true

_contact_motion: &contact_motion {displacement_m: [0.0, 0.0, -0.35], duration_s: 15.0}

_contact_coupling: &contact_coupling
  mode: environment
  coupled_axes: [false, false, true]
  c: 0.5
  level: velocity
  stiffness_n_per_m: 1000

# Fig. 3: F_d = 0, 10 epochs; target: the epoch-10 peak force at most 25 % of epoch 1's.
# Two changes from the paper's set-up, both for the sensor's noise (docs/results.md, "Sensor
# noise over ten seeds"); the paper's Q = 0.99 and SAP contact are one --set away:
# - Q = 1 with a zero-phase Q filter at 1 Hz instead of the scalar Q = 0.99. With F_d = 0 what
#   the ILC must learn is a slow retreat of the pad from the box over the 6 s contact phase, well
#   below 1 Hz. The sensor's noise is white up to the 100 Hz Nyquist rate, and the filter (run
#   forwards and backwards: a noise bandwidth of 0.83 Hz) lets 9 % of its standard deviation into
#   each update. The scalar Q = 0.99 forgets 1 % of the retreat each epoch, so the pad creeps back
#   onto the box and each epoch relearns it from a reading mostly of noise. At 0.5 N of noise 3
#   of 10 seeds met the target with the paper's learning, 9 of 10 with this (a 0.5 Hz filter: 7).
# - Hunt-Crossley contact ("similar"), as contact-force: with SAP's and the same learning 7 of 10
#   seeds met it. SAP's linear dissipation puts a force of relaxation time x stiffness x speed on
#   the pad the moment it touches (0.04 N per mm/s), so a wobble of the learned approach shows at
#   the touch; Hunt-Crossley's force starts from zero there.
contact-box:
  <<: *press_box
  description: "Sec. IV-A / Fig. 3: pad 1.35 -> 1.0 m in 15 s onto a soft box (top 1.08 m), F_d = 0, c = 0.5, ILC Q 1 (1 Hz Q filter) L 1"
  controller_rate_hz: 200
  plant_config: {discrete_contact_approximation: similar}
  boxes: {box: *soft_box}
  task:
    analysis: contact
    settle_time_s: 1.0
    arms:
      left:
        motion: *contact_motion
        coupling: *contact_coupling
        ilc: {enabled: true, q: 1.0, q_filter_hz: 1.0, l: 1.0}

# As contact-box on press-box's stiff box (modulus 1e6 Pa, 4.25e4 N/m under the pad), F_d = 0,
# 10 epochs; target as contact-box. The check with the arm in the loop (station/loop/force_loop.py)
# accepts c up to 0.046 m/N here at 200 Hz (stable up to 0.060): c = 0.04 m/N, the damping ratio
# of the force loop 0.15 at 33 Hz. The paper's c = 0.5 is refused (unstable: the pad bounced with
# 65-127 N spikes). In epoch 1 the pad hits the box at 9.82 s (a 60 N impact peak), and the
# DMP's attractor, 8 cm below the box's top, then presses with about beta_z (g - y) / c = 24 N
# (22.5 N at the end) until the ILC learns that offset away.
contact-box-stiff:
  <<: *press_box
  description: "as contact-box on press-box's stiff box (4.25e4 N/m), F_d = 0, c = 0.04 (the arm-aware gain check's), ILC Q 0.99 L 1"
  controller_rate_hz: 200
  task:
    analysis: contact
    settle_time_s: 1.0
    arms:
      left:
        motion: *contact_motion
        coupling:
          <<: *contact_coupling
          c: 0.04
          stiffness_n_per_m: 42500
        ilc: {enabled: true, q: 0.99, l: 1.0}

# Fig. 5: as contact-box with F_d = 4 N (the box pushing the pad up) from 9.814 s on, the time the
# uncoupled motion reaches the box's top, the same in every epoch; 9 epochs; target: RMS force
# error over the contact phase (9.814-16 s) of the last epoch below 0.5 N (the paper's; 0.1 N
# asked since). What is left is the force's rise at the step, so the learned term must shape the
# impact within tens of ms: 1000 kernels (15 ms apart), the zero-phase Q filter at 15 Hz, the
# error 30 ms (6 samples; the command path's and servo's lag) ahead, and learning from the force
# on the pad, not the sensor's reading of the pad's own 0.35 kg inertia (README, contact-force).
# The contact is Hunt-Crossley's ("similar"), not SAP's: SAP's linear dissipation puts a force of
# relaxation time x stiffness x speed on the pad the moment it touches (0.04 N per mm/s here), so
# a learned approach that reaches the box one controller sample before the step takes that jump
# into the contact phase or not, and at some forces the ILC flipped between the two from epoch to
# epoch (at F_d = 3 N: 0.032 and 0.073 N). Hunt-Crossley's damping grows with the press (5 s/m x
# the force), so the force starts from zero at the touch (docs/results.md, contact-force).
contact-force:
  <<: *press_box
  description: "Sec. IV-A / Fig. 5: as contact-box with F_d = 4 N from 9.814 s (the uncoupled motion meets the box top), ILC"
  controller_rate_hz: 200
  plant_config: {discrete_contact_approximation: similar}
  boxes: {box: *soft_box}
  task:
    analysis: contact
    settle_time_s: 1.0
    arms:
      left:
        motion: *contact_motion
        coupling:
          <<: *contact_coupling
          desired_force:
            variable: time
            interpolation: previous
            breaks: [0.0, 9.814]
            values_n: [[0.0, 0.0, 0.0], [0.0, 0.0, 4.0]]
        ilc: {enabled: true, q: 0.99, l: 1.0, n_kernels: 1000, q_filter_hz: 15, lead_s: 0.03,
              compensate_tool_inertia: true, noise_gain: true}

# ------------------------------------------------------------------------------------------------
# Drawing on the table (issue 24; analysis: experiments/drawing.py, `coupled-dmp plot DIR`).
#
# The left pad, pointing down, draws a stroke on a drawing board lying on the table with F_d = 3 N
# along the table's normal (world +z: the board pushing the pad up, as contact-force's values_n
# [0, 0, 4]), the demonstration taught 1 cm above the board's top, so that the force coupling must
# find the surface; the DMP is coupled on z only (x and y follow the demonstration) and learned by
# ILC on z.
# - The surface: a fixed, compliant drawing board, 0.45 x 0.45 x 0.02 m, on the table's top
#   (0.88 m), its top face at 0.90 m. The table itself is rigid (pad and table both rigid
#   hydroelastic: point contact, some 1e5 N/m), which would need c ~ 0.04 m/N as contact-box-stiff,
#   and the DMP's steady offset c e / beta_z would then leave the whole 1 cm gap for the ILC to
#   learn. The board is as soft under the pad as the soft box of contact-box (E / H = 2.27e3 Pa /
#   0.01 m = 2.27e5 N/m^3, the soft box's 2.27e4 Pa / 0.1 m; about 1.0e3 N/m under the 4 cm pad),
#   so the gains of contact-box carry over. Thin (2 cm), its pressure field is flat over its top
#   except within 1 cm of its edges; 0.45 m wide, centred under the start, it holds a stroke of up
#   to 15 cm in any direction with the pad (radius 4 cm) 3 cm inside its edges.
# - Friction: the board's 0.3, which Drake combines with the pad's rubber (1.0) into
#   2 mu1 mu2 / (mu1 + mu2) = 0.46 between them: a real board under a rubber pad (the issue asks
#   0.3-0.5). The tangential force is about 0.46 x 3 N = 1.4 N while the pad slides.
# - The motion: a recorded handwriting stroke, the LASA dataset's CShape demonstration 1 (tests/
#   data/README.md; 0.12 m on its larger side, 0.30 m long, starting and ending nearly at rest),
#   relative to its first sample, put at the pad's start 1 cm above the board, (0.6, 0.4, 0.91) m,
#   its goal its own (3.8 mm in -x, 9.4 cm in -y), its 3.87 s stretched to 8 s (the pen's speed up
#   to 6.0 cm/s, 3.8 on average); 100 kernels.
# - F_d ramps linearly from 0 at t = 0 to 3 N at 1 s and holds; the stroke, over which the analysis
#   judges the force, runs from the end of the ramp (1 s; the pen has drawn 1.6 cm of its 30 cm by
#   then, which the path error over the whole motion covers) to the end of the motion (8 s).
# - plan_task's ripple warning (0.16 N at 34 Hz, predicted for a pad at rest in its dent) holds
#   once the pad stops: in the settle time after the stroke of epoch 9 the true force rings at
#   33.7 Hz, 0.067 N standard deviation. While the pad slides it does not: 5.4 mN over the stroke
#   (the dent-wall friction then points along the slide, not the press).
# - Faster strokes chatter, the more so the lighter the press: this stroke in its own 3.87 s (up to
#   12.6 cm/s; c and the ramp scaled with the duration) chattered at 10-20 Hz in epoch 1 (the true
#   force near 2 N, contact lost between 1.2 and 3.0 s), not in epochs 2-3 (3 N); in 3 s (up to
#   16 cm/s) epoch 1 lost contact too and epoch 3 kept it (RMS error 0.081 N). LASA's Sshape 0 in
#   3 s (up to 20 cm/s) chattered at 12 Hz in every epoch (force std 1.1 N, contact lost; 0.92 N
#   RMS in epoch 3). At 8 s this stroke moves at most 6.0 cm/s.
# - c = 0.27 m/N: contact-box's c / tau (0.5 m/N / 15 s) at tau = 8 s, so the force loop is the
#   same; the check with the arm in the loop gives it a damping ratio of 0.25 at 47 Hz (c accepted
#   up to 0.40 m/N, stable up to 0.53).
# - ILC: the paper's (Q = 0.99, L = 1, 30 kernels, no Q filter, a one-sample lead). With
#   contact-force's (400 kernels, a 5 Hz Q filter, a 30 ms lead, the tool's inertia compensated) the
#   true RMS error over the stroke came to 0.0061 N at epoch 9 instead of 0.0093 N: both far below
#   the 0.5 N asked, so the simpler is kept. There is no impact to shape: the force is taken up on
#   the ramp, and the feedback alone (epoch 1) leaves 0.53 N of RMS error, the DMP's offset
#   c e / beta_z falling short of the 1 cm gap plus the board's 3 mm dent by e = 0.5 N.
_drawing_board: &drawing_board
  size_xyz_m: [0.45, 0.45, 0.02]
  mass_kg: 1.0
  hydroelastic_modulus_pa: 2.27e+3
  friction: 0.3
  pose: {xyz_m: [0.6, 0.4, 0.89], rpy_deg: [0.0, 0.0, 0.0]}
  fixed: true

draw-demonstration:
  description: "beyond the paper: the left pad draws a 2-D stroke on a compliant board on the table, taught 1 cm above it, F_d = 3 N on z, ILC on z"
  model_drivers: {left: *driver}
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [-0.000002, 1.108470, 0.000001, -1.438447, -0.000001, 0.594687, -0.000001]
  table: *table
  boxes: {board: *drawing_board}
  controller_rate_hz: 200
  task:
    analysis: drawing
    settle_time_s: 0.5
    arms:
      left:
        motion:
          demonstration: {file: demonstrations/lasa_cshape_1.csv, frame: relative}
          duration_s: 8.0
          n_kernels: 100
        coupling:
          mode: environment
          coupled_axes: [false, false, true]
          c: 0.27
          level: velocity
          stiffness_n_per_m: 1000
          desired_force:
            variable: time
            interpolation: linear
            breaks: [0.0, 1.0]
            values_n: [[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]]
        ilc: {enabled: true, q: 0.99, l: 1.0}

# ------------------------------------------------------------------------------------------------
# Wiping the table (issue 26; analysis: experiments/wiping.py, `coupled-dmp plot DIR`).
#
# The left pad, pointing down, wipes a circle on the drawing board of draw-demonstration (the
# same compliant board on the table, its top at 0.90 m, friction 0.3, 0.46 with the pad's rubber)
# with F_d = 5 N along the table's normal (world +z), a rhythmic DMP (motion.periodic) coupled on
# z only and learned per period by the ILC over the phase within the period.
# - The motion: a hand-drawn circle, 0.13 m across at 0.5 Hz (station/scenario/demonstrations/
#   wipe_circle.csv, made by tools/make_wipe_demonstration.py: 3 periods with a hand's variation),
#   its frequency estimated from the file, relative to its first sample, put at the pad's start
#   1 cm above the board, (0.6, 0.4, 0.91) m; the circle's centre is then (0.535, 0.4) m, its
#   pad (radius 4 cm) at least 3 cm inside the board's edges. The pad moves at up to 20 cm/s.
# - F_d = 5 N from t = 0 (no ramp: in free air the error -F_d drives the descent; a ramp only
#   slowed it, the landing then came in period 3 instead of 2).
# - c = 0.0107 m/N: draw-demonstration's c / tau (0.27 m/N / 8 s, itself contact-box's) at tau =
#   1/Omega = 0.318 s, so the force loop is as stiff as theirs. The check with the arm in the loop
#   (plan_task, at the anchor's posture) accepts c up to 0.0153 m/N (damping ratio 0.1), stable
#   up to 0.0200; check_periodic_gains alone (the DMP on a 1000 N/m surface) would allow 0.126.
#   Feedback alone sinks the DMP by c F_d / beta_z = 4.5 mm, less than the 1 cm gap: the ILC
#   takes the pad down.
# - ILC: Q = 0.99, L = 2, 50 kernels over the phase within the period, updated at the end of
#   every period (PeriodicILCMemory, motion.periodic.learn_per_period); the learned term carries
#   from period to period. In contact the error shrinks by about 1 - L c k / (beta_z + c k) =
#   0.06 per period (k = 1000 N/m); in free air the pad sinks by L c F_d / beta_z = 8.9 mm per
#   period. With L = 1 (the paper's) the landing came a period later (period 3).
# - plan_task's ripple warning (0.57 N at 40 Hz, predicted for a pad at rest in its dent) does
#   not apply while the pad slides (draw-demonstration's finding).
# - Measured (`coupled-dmp run wipe-table --epochs 1 --out DIR`, 2026-12-24; docs/results.md
#   "Wiping"): period RMS error 5.0, 2.97, 0.50, 0.17, 0.12 N, 0.068 N from period 12 on; the
#   pad lands in period 2 and chatters there near 15 Hz, then keeps contact (3.29 N at the least
#   from period 3); in-plane path within 3.5 mm of the demonstration at the same phase.
wipe-table:
  description: "beyond the paper: the left pad wipes a 0.13 m circle at 0.5 Hz on a compliant board on the table, taught 1 cm above it, F_d = 5 N on z, periodic DMP, ILC per period on z"
  model_drivers: {left: *driver}
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [-0.000002, 1.108470, 0.000001, -1.438447, -0.000001, 0.594687, -0.000001]
  table: *table
  boxes: {board: *drawing_board}
  controller_rate_hz: 200
  task:
    analysis: wiping
    settle_time_s: 0.0
    arms:
      left:
        motion:
          demonstration: {file: demonstrations/wipe_circle.csv, frame: relative, smoothing_s: 0.1}
          periodic: {periods: 30}
          n_kernels: 50
        coupling:
          mode: environment
          coupled_axes: [false, false, true]
          c: 0.0107
          level: velocity
          stiffness_n_per_m: 1000
          desired_force:
            variable: time
            interpolation: previous
            breaks: [0.0]
            values_n: [[0.0, 0.0, 5.0]]
        ilc: {enabled: true, q: 0.99, l: 2.0, n_kernels: 50}

# Wiping a slope (issue 26): wipe-table on the same board tilted 5 deg about world x through its
# centre, which the demonstration does not know (taught flat, 1 cm above the untilted top). Its top
# rises along +y by tan 5 deg: under the circle (y 0.335-0.465 m) it lies 4.3 to 15.7 mm below
# the taught height; the ILC learns that over the phase. Everything else is wipe-table's; the
# analysis takes the normal of the tilted top (experiments/wiping.py). The tilted board's lower
# edge dips 1 cm into the table: both are welded to the world, so the plant ignores that contact.
_sloped_board: &sloped_board
  <<: *drawing_board
  pose: {xyz_m: [0.6, 0.4, 0.89], rpy_deg: [5.0, 0.0, 0.0]}

wipe-slope:
  description: "beyond the paper: wipe-table on the board tilted 5 deg about x, which the demonstration does not know"
  model_drivers: {left: *driver}
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [-0.000002, 1.108470, 0.000001, -1.438447, -0.000001, 0.594687, -0.000001]
  table: *table
  boxes: {board: *sloped_board}
  controller_rate_hz: 200
  task:
    analysis: wiping
    settle_time_s: 0.0
    arms:
      left:
        motion:
          demonstration: {file: demonstrations/wipe_circle.csv, frame: relative, smoothing_s: 0.1}
          periodic: {periods: 30}
          n_kernels: 50
        coupling:
          mode: environment
          coupled_axes: [false, false, true]
          c: 0.0107
          level: velocity
          stiffness_n_per_m: 1000
          desired_force:
            variable: time
            interpolation: previous
            breaks: [0.0]
            values_n: [[0.0, 0.0, 5.0]]
        ilc: {enabled: true, q: 0.99, l: 2.0, n_kernels: 50}

# Wiping with both arms (issue 26's bimanual task): both pads wipe one board, each pressing
# F_d = 5 N along z (its environment coupling, as wipe-table's), each taught alone: the left by
# wipe-table's circle (0.13 m across), the right by another hand's (0.11 m across, another
# hand's variation: tools/make_wipe_demonstration.py --seed 27 --radius-m 0.055). The right
# follows the left in the board's plane through a virtual spring (second_coupling, x and y,
# d_d = p_right - p_left = (0, -0.8, 0) m, lf 1; the left leads), learned per period by its own
# ILC memory (second_ilc): the two pads end up wiping as one wiper. Both oscillators run at the
# one frequency given (0.5 Hz): a bimanual skill has one clock. Gains, each from a measured
# failure (6-30 periods of this scenario, 2026-12-24): the spring's loop gain is high (c k = 10
# at tau = 1/Omega), so its ILC has L = 1 (L = 2 alternated from period to period: the relative
# error rose 1.5 -> 3.5 mm over periods 3-6) and a 2 Hz Q filter (without it the learned term
# grew from period 8 on until the IK left its reach at 53.9 s); the pressing ILCs have L = 2.5
# (with wipe-table's 2.0 the right pad, taught on a circle 1 mm higher on average, still
# bounced off the board for 20 ms at the start of period 3).
_wide_board: &wide_board
  <<: *drawing_board
  size_xyz_m: [0.45, 1.1, 0.02]
  pose: {xyz_m: [0.6, 0.0, 0.89], rpy_deg: [0.0, 0.0, 0.0]}

_wipe_pressing: &wipe_pressing
  mode: environment
  coupled_axes: [false, false, true]
  c: 0.0107
  level: velocity
  stiffness_n_per_m: 1000
  desired_force:
    variable: time
    interpolation: previous
    breaks: [0.0]
    values_n: [[0.0, 0.0, 5.0]]

wipe-bimanual:
  description: "beyond the paper: both pads wipe one board, each circle taught alone (0.13 / 0.11 m), F_d = 5 N on z each; the right follows the left in x, y by a virtual spring (d_d = (0, -0.8, 0) m), ILC per period"
  model_drivers: *both_drivers
  arms:
    left:
      <<: *arm
      base: *left_base
      initial_positions_rad: [-0.000002, 1.108470, 0.000001, -1.438447, -0.000001, 0.594687, -0.000001]
    right:
      <<: *arm
      base: *right_base
      initial_positions_rad: [-0.000002, 1.108470, 0.000001, -1.438447, -0.000001, 0.594687, -0.000001]
  table: *table
  boxes: {board: *wide_board}
  controller_rate_hz: 200
  task:
    analysis: wiping-bimanual
    settle_time_s: 0.0
    arms:
      left:
        motion:
          demonstration: {file: demonstrations/wipe_circle.csv, frame: relative, smoothing_s: 0.1}
          periodic: {frequency_hz: 0.5, periods: 30}
          n_kernels: 50
        coupling: *wipe_pressing
        ilc: {enabled: true, q: 0.99, l: 2.5, n_kernels: 50}
      right:
        motion:
          demonstration: {file: demonstrations/wipe_circle_right.csv, frame: relative, smoothing_s: 0.1}
          periodic: {frequency_hz: 0.5, periods: 30}
          n_kernels: 50
        coupling: *wipe_pressing
        second_coupling:
          mode: virtual_spring
          coupled_axes: [true, true, false]
          c: 0.05
          level: velocity
          leader_follower: 1.0
          stiffness_n_per_m: 200
          desired_distance_m: [0.0, -0.8, 0.0]
        ilc: {enabled: true, q: 0.99, l: 2.5, n_kernels: 50}
        second_ilc: {enabled: true, q: 0.99, l: 1.0, n_kernels: 50, q_filter_hz: 2.0}
