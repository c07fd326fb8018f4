# A user's own scenario file, read by examples/own_scenario_file.py with
#   load_scenario("my-contact", filename="examples/my_scenarios.yaml").
# It has the structure of `contact-short` in station/scenario/scenarios.yaml (the left pad pointing down
# above a box on a table, force coupling on z with F_d = 0, ILC), written out in full: YAML anchors
# (&name / *name) work only within one file, so the package's own anchors are not available here.
# Every key is checked against the typed schema (station/scenario/schema.py); a misspelt key or a bad
# value is an error naming the dotted key. Units: m, deg, kg, Pa, N, s; positions in the world
# frame (z up, floor at 0, the arms' bases on 0.9 m pedestals at y = +-0.4 m, facing +x).
#
# Changed from contact-short:
# - the box: 0.25 x 0.25 x 0.22 m (was 0.3 x 0.3 x 0.2), softer (modulus 2e5 Pa, was 1e6 Pa),
#   shifted 2 cm forward and 1 cm to the left (still under the pad), its top at 1.10 m
#   (was 1.08 m);
# - the coupling gain c = 0.02 m/N (was 0.01), with the stiffness the gain check assumes lowered
#   to 3000 N/m (the softer box in series with the arm);
# - a shorter motion, 1.35 -> 1.08 m in 1.5 s (was -> 1.07 m in 3 s), 0.3 s of settling, so that
#   an epoch is 1.8 s of simulated time.

_arm: &arm
  pedestal_width_m: 0.3
  tool: pad

my-contact:
  description: "left pad 1.35 -> 1.08 m in 1.5 s into a smaller, softer box (top 1.10 m), c 0.02"
  controller_rate_hz: 200
  # The arm's joint servo: Drake's SimIiwaDriver, kp 400 /s^2 on every joint (kd = 2 sqrt(kp),
  # ki = 1), its interpolator every plant step (1 ms).
  model_drivers:
    left: !IiwaDriver
      control_mode: position_only
      desired_kp_gains: [400, 400, 400, 400, 400, 400, 400]
      lcm_status_period: 0.001
  arms:
    left:
      <<: *arm
      base: {xyz_m: [0.0, 0.4, 0.9], rpy_deg: [0.0, 0.0, 0.0]}
      # The pad pointing down at (0.6, 0.4, 1.35) m (press-box's initial posture).
      initial_positions_rad: [-0.000002, 0.513062, -0.000000, -1.233448, 0.000000, 1.395072, -0.000002]
  table:
    size_xyz_m: [0.6, 1.2, 0.05]
    top_center: {xyz_m: [0.6, 0.0, 0.88], rpy_deg: [0.0, 0.0, 0.0]}
  boxes:
    box:
      size_xyz_m: [0.25, 0.25, 0.22]
      mass_kg: 1.0
      hydroelastic_modulus_pa: 2.0e+5
      friction: 0.9
      # Box centre: on the table top (0.88 m) plus half its height, so its top is at 1.10 m.
      pose: {xyz_m: [0.62, 0.41, 0.99], rpy_deg: [0.0, 0.0, 0.0]}
      # Welded in place: it is only pressed, so no box-table contact needs computing.
      fixed: true
  task:
    settle_time_s: 0.3
    arms:
      left:
        motion: {displacement_m: [0.0, 0.0, -0.27], duration_s: 1.5}
        coupling:
          mode: environment
          coupled_axes: [false, false, true]
          c: 0.02
          level: velocity
          stiffness_n_per_m: 3000
        ilc: {enabled: true, q: 0.99, l: 1.0}
