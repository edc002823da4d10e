# Test-only device: a textbook planar 2R arm (see model.xml). Values are arbitrary but physical.
name: two-link
description: Test 2R planar arm with closed-form dynamics
kinematics: {model: model.xml, ee_site: ee, task_axes: xy}
actuation:
  command: torque
  torque_constant_nm_per_a: [0.1, 0.1]
  transmission: gear
  pulley_radius_m: [1.0, 1.0]
  gear_ratio: [50.0, 50.0]
  rotor_inertia_kgm2: [0.0, 0.0]
  rated_torque_nm: [1.0, 1.0]
  peak_torque_nm: [2.0, 2.0]
  current_loop_bandwidth_hz: [500.0, 500.0]
sensing:
  encoder_counts_per_rev: [100000, 100000]
  encoder_location: motor
  current_noise_std_a: [0.0, 0.0]
  current_resolution_a: [0.0, 0.0]
  control_period_s: 0.001
  physics_timestep_s: 0.001
  latency_s: 0.0
plant:
  mass_scale: 1.0
  friction:
    coulomb: [0.0, 0.0]
    viscous: [0.0, 0.0]
    direction_asymmetry: [0.0, 0.0]
    viscous_direction_asymmetry: [0.0, 0.0]
    stribeck_ratio: [1.0, 1.0]
    stribeck_velocity: [0.01, 0.01]
    bristle_stiffness: [1000.0, 1000.0]
    bristle_damping: [0.0, 0.0]
  friction_ripple: {amplitude: [0.0, 0.0], wavelength: [1.0, 1.0]}
  warmup: {coulomb_drop: 0.0, viscous_drop: 0.0, time_constant_s: 600.0}
  cogging: {amplitude_nm: [0.0, 0.0], periods_per_rev: [0, 0]}
  variation:
    scale: 0.0
    body_mass: 0.0
    body_com: 0.0
    body_inertia: 0.0
    rotor_inertia: 0.0
    torque_constant: 0.0
    coulomb: 0.0
    viscous: 0.0
    current_offset_a: [0.0, 0.0]
model:
  mass_scale: 1.0
  friction: {coulomb: [0.0, 0.0], viscous: [0.0, 0.0]}
safety:
  max_force_n: 50.0
  max_torque_nm: 100.0
  max_joint_velocity: [5.0, 5.0]
  joint_position_min: [-3.0, -3.0]
  joint_position_max: [3.0, 3.0]
  max_effort_rate: [100000.0, 100000.0]
  watchdog_s: 0.05
  max_deadline_misses: 20
  safe_state: torque_off
exercise:
  clock:
    centre_m: [0.35, 0.1]
    radius_m: 0.1
    move_time_s: 2.0
    hold_time_s: 0.5
