# Rehab-Exos upper-limb exoskeleton, right arm (Rehab-Exos paper: ../shared/seeds/004_*.txt).
# Every value names its source:
#   [R]  the Rehab-Exos paper, section, table or equation given
#   [A]  assumption, reason given
# See docs/REHAB_EXOS.md for the equations and the experiments.
name: rehab-exos
description: Elastic-joint upper-limb exoskeleton (4 actuated joints, joint torque sensors), Rehab-Exos

kinematics:
  model: model.xml          # MJCF; joint order = actuator order (J1, J2, J3, J4)
  ee_site: ee               # the handle (centre of the hand's grasp)
  task_axes: xyz            # x forward, y left, z up (gravity along -z)

actuation:
  # The drives' current loops as torque sources [R] sec. II-C ("programmable current driver");
  # the controller commands the motor torque at the joint (link side).
  command: torque
  # [A] frameless torque motors: 1.5 N m peak at the motor gives the 150 N m of [R] sec. II-A
  # through the 100:1 Harmonic Drive; J3 a 48 V DC motor [R] sec. II-C with a 50:1 tendon
  # reduction [A] and the same 150 N m at the joint [A] (one supervisor torque limit).
  torque_constant_nm_per_a: [0.2, 0.2, 0.06, 0.2]
  transmission: gear
  gear_ratio: [100.0, 100.0, 50.0, 100.0]       # [R] sec. II-A (J3 [A])
  # Reflected motor inertia 3.742 kg m^2 for J1, J2, J4 [R] sec. III-A1 (the value Table V's
  # frequencies follow from; sec. II-A's "2.5 kg m^2" does not reproduce them): 3.742 / 100^2.
  # J3 [A]: 0.3 kg m^2 reflected.
  rotor_inertia_kgm2: [3.742e-4, 3.742e-4, 1.2e-4, 3.742e-4]
  rated_torque_nm: [0.6, 0.6, 1.2, 0.6]         # [A] 40 % of peak (continuous)
  peak_torque_nm: [1.5, 1.5, 3.0, 1.5]          # 150 N m at J1, J2, J4 [R] sec. II-A; J3 likewise [A]
  current_loop_bandwidth_hz: [1000.0, 1000.0, 1000.0, 1000.0]  # [A] typical current drive
  elastic:
    # k_t: the joint's overall torsional stiffness at the output, 11.38 kN m/rad [R] sec. II-B
    # (the torque sensor's 30 kN m/rad in series with the Harmonic Drive's); c_t = 11.8 N m s/rad
    # [R] sec. III-A1 (half-power bandwidth). J3's tendon [A]: 3 kN m/rad, 5 N m s/rad.
    stiffness_nm_per_rad: [11380.0, 11380.0, 3000.0, 11380.0]
    damping_nms_per_rad: [11.8, 11.8, 5.0, 11.8]
  voltage_limit:                                # eq. (14)
    supply_v: [170.0, 170.0, 48.0, 170.0]       # [R] sec. II-C
    resistance_ohm: [1.5, 1.5, 1.0, 1.5]        # [A] winding terminal resistance
    back_emf_v_s_per_rad: [0.2, 0.2, 0.06, 0.2] # [A] = Kt in SI units

sensing:
  # [A] 2048-line incremental encoders on the motors, x 4 edges: 7.7 urad at the joint.
  encoder_counts_per_rev: [8192, 8192, 8192, 8192]
  encoder_location: motor   # [R] sec. II-C: one incremental encoder per motor; no link encoder
  current_noise_std_a: [0.0, 0.0, 0.0, 0.0]     # no current measurement used
  current_resolution_a: [0.0, 0.0, 0.0, 0.0]
  control_period_s: 0.0005                      # [R] sec. II-C: 2 kHz
  physics_timestep_s: 0.00025                   # 4 kHz: 100 steps per period of the 40 Hz mode
  latency_s: 0.0005                             # [A] one EtherCAT cycle
  joint_torque:
    full_scale_nm: [200.0, 200.0, 60.0, 200.0]  # [A] the ADC's span
    adc_bits: 14                                # [R] sec. II-C: 14-bit ADC channels
    noise_std_nm: [0.05, 0.05, 0.03, 0.05]      # [A] pre-amplified bridge

# The simulated robot's truth. Controllers never read this block.
plant:
  mass_scale: 1.0
  friction:
    # Motor-side friction at the link (the motor and the Harmonic Drive's wave generator): the
    # static tau_A and viscous c_m of eq. (13) [A]: a 100:1 harmonic drive of this size has a
    # no-load starting torque of a few N m at the output.
    coulomb: [2.0, 2.0, 0.8, 1.6]
    viscous: [4.0, 4.0, 1.0, 3.0]
    direction_asymmetry: [0.1, -0.08, 0.05, 0.12]  # [A] friction by direction
    viscous_direction_asymmetry: [0.05, 0.05, 0.0, -0.05]
    stribeck_ratio: [1.3, 1.3, 1.2, 1.3]          # [A]
    stribeck_velocity: [0.02, 0.02, 0.02, 0.02]   # rad/s [A]
    bristle_stiffness: [1.0e5, 1.0e5, 2.0e4, 1.0e5]  # N m/rad [A]: ~20 urad pre-sliding
    bristle_damping: [600.0, 600.0, 100.0, 600.0]   # N m s/rad [A]: damped pre-sliding mode
  friction_ripple:
    amplitude: [0.05, 0.05, 0.0, 0.05]            # [A] flexspline engagement, 2 per wave-generator turn
    wavelength: [0.0314159, 0.0314159, 1.0, 0.0314159]
  warmup:
    coulomb_drop: 0.05
    viscous_drop: 0.1
    time_constant_s: 600.0
  cogging:
    amplitude_nm: [0.0, 0.0, 0.0, 0.0]            # [A] frameless torque motors, no slotting ripple modelled
    periods_per_rev: [0, 0, 0, 0]
  elastic:
    stiffness_nm_per_rad: [11380.0, 11380.0, 3000.0, 11380.0]   # [R] (see actuation.elastic)
    damping_nms_per_rad: [11.8, 11.8, 5.0, 11.8]
    stiffness_spread: 0.05                        # [A] +-5 % unit to unit
    damping_spread: 0.2                           # [A]
  joint_torque:
    bias_nm: [0.5, 0.5, 0.2, 0.5]                 # [A] bridge offset after power-on
    # [R] eq. (5): reading per N m of non-axial moment 0.067 (J3: a tendon, no spoke) [A].
    crosstalk_sensitivity: [0.067, 0.067, 0.0, 0.067]
    mounting_error_nm: [0.4, 0.4, 0.0, 0.3]       # [A] a misaligned mounting, periodic in q
  variation:
    scale: 1.0
    body_mass: 0.05
    body_com: 0.05
    body_inertia: 0.10
    rotor_inertia: 0.05
    torque_constant: 0.03
    coulomb: 0.2
    viscous: 0.2
    current_offset_a: [0.0, 0.0, 0.0, 0.0]

model:
  mass_scale: 1.03          # [A] CAD masses 3 % off
  friction:                 # catalogue values [A] (not the plant's)
    coulomb: [2.0, 2.0, 0.8, 2.0]
    viscous: [4.0, 4.0, 1.0, 4.0]

safety:
  max_force_n: 1.0                              # no prismatic joints
  max_torque_nm: 140.0                          # [A] below the 150 N m peak [R] sec. II-A
  max_joint_velocity: [3.0, 3.0, 3.0, 3.0]      # rad/s [A]
  joint_position_min: [-0.7, -0.5, -1.0, 0.0]
  joint_position_max: [1.6, 2.0, 1.0, 2.4]
  max_effort_rate: [100000.0, 100000.0, 100000.0, 100000.0]  # N m/s [A] 50 N m per 0.5 ms tick: the JTFC loops keep to 90 % of it themselves (ActuatorMap::limit_rate) and render the stiff wall's strike (T4) within it; a fault's spike of 112 N m trips
  watchdog_s: 0.01                              # [A] 20 control periods at 2 kHz
  max_deadline_misses: 20                       # [A] as libfranka (10 ms at 2 kHz)
  safe_state: damped_stop                       # [A] the wearer's arm is not dropped: effort -D qd
  stop_damping: [20.0, 20.0, 10.0, 10.0]        # N m s/rad [A]
  max_interaction_force_n: 80.0                 # [A] hand force (a controller's estimate), not stated in [R]

# The torque sensor's four-spoke geometry [R] Table I and its steel [R] sec. II-B (AISI 630,
# E = 196 GPa): eq. (1)-(2) give its axial stiffness (`rehab natural-frequencies` prints it
# beside the paper's 30 kN m/rad). The plant's series stiffness is actuation.elastic's k_t.
design:
  torque_sensor:
    youngs_modulus_pa: 196.0e9
    outer_radius_m: 0.078
    inner_radius_m: 0.038
    beam_length_m: 0.024
    beam_side_m: 0.004

exercise:
  natural_frequencies:
    # The reference pose: the arm forward, the elbow bent, the hand at (0.40, 0, -0.15) m from the
    # shoulder [A] (in the workspace the experiments use), by inverse
    # kinematics with J1 = J3 = 0: J2 24.8 deg, J4 89.2 deg.
    pose_deg: [0.0, 24.8, 0.0, 89.2]
    chirp_start_hz: 4.0
    chirp_end_hz: 90.0
    duration_s: 12.0
    amplitude_nm: 15.0          # [A] breaks the motor's stiction through the sweep
    brake_kp_nm_per_rad: 3000.0 # [A] the other joints held
    hold_bandwidth_hz: 1.0      # [A] the joint under test barely held

  transparency:
    # [A] in front of the right shoulder, at chest height (0.33 m below the shoulder): with J3
    # held the circle's sideways motion is the abduction J1's: -24 to +39 deg here (5 cm out to the
    # right, where abduction has room).
    centre_m: [0.25, -0.05, -0.33]
    diameter_m: 0.3                    # [R] sec. V-A2
    slow_deg_s: 45.0                   # [R]
    fast_deg_s: 90.0                   # [R]
    ramp_s: 1.0
    # [A] a person moving voluntarily: tens of N m/rad at the shoulder, less at the elbow; the
    # value sets how closely the arm follows, not the torque the exoskeleton costs.
    joint_stiffness_nm_per_rad: [40.0, 40.0, 20.0, 20.0]
    joint_damping_nms_per_rad: [3.0, 3.0, 1.5, 1.5]
    hand_stiffness_n_per_m: 400.0      # [A] single contact
    hand_damping_ns_per_m: 20.0
    centre_spread_m: 0.03              # [A] people's size
    impedance_spread: 0.3

  sine_test:                           # [R] sec. V-A1: 10 deg ~ 0.2 rad range at 0.5 Hz
    range_rad: 0.2
    frequency_hz: 0.5
    cycles: 10
    settle_s: 2.0

  wall:
    # A plane slanted 30 deg, pressed down and forward [A] (sec. V-B: "a slanted flat surface"),
    # 5 cm below the reference pose's hand.
    point_m: [0.40, 0.0, -0.20]
    normal: [0.5, 0.0, -0.866]
    # [R] sec. V-B names eq. (23), (27), (28) as the inner loops, without eq. (18)'s alpha (which
    # sec. V-A1 uses for transparency); with alpha 0.7 JTFC1's force error was 86-178 N.
    alpha: 0.0
    # The experimenter's hand [A]: a firm grasp, 1-3 kN/m and tens of N s/m in pressing tasks.
    hand_stiffness_n_per_m: 1500.0
    hand_damping_ns_per_m: 40.0
    hand_mass_kg: 0.5
    hand_spread: 0.2
    slide_force_n: [22.0, 55.0]        # Table VIII: T1 ~22-25 N, T2 ~51-66 N
    slide_amplitude_m: 0.08
    slide_frequency_hz: 0.4
    strike_force_n: [90.0, 125.0]      # Table VIII: T3 peaks ~83-104 N, T4 ~112-137 N
    strike_rise_s: [0.7, 0.22]         # [A] giving Table VIII's slopes (~120-160, ~520-620 N/s)
    # [A] each strike's intent starts 1 cm outside the plane ("collision with a surface", sec.
    # V-B): the handle meets the wall at about 0.4 m/s in T4 and 0.15 m/s in T3. The paper also
    # says the experimenter "pushed the end-effector on the surface" and gives no approach
    # speed; at 40 kN/m the result hinges on it (docs/REHAB_EXOS.md, "the strike's approach").
    strike_start_m: 0.01

identification:
  crosstalk:
    poses: 414                          # [R] sec. II-B
    # The poses' box [A]: the arm's working range in front of the body.
    min_deg: [-20.0, -10.0, -30.0, 15.0]
    max_deg: [50.0, 90.0, 30.0, 115.0]
    move_s: 0.15                        # at least; longer moves at speed_rad_s
    speed_rad_s: 1.0
    hold_s: 0.3                         # the 20-40 Hz joint modes settle (zeta ~0.1)
    average_s: 0.1                      # 200 readings at 2 kHz, two periods of the slowest mode
    hold_kp_nm_per_rad: 3000.0          # [A] stiff: friction leaves < 1 mrad

controller:
  velocity_filter_hz: 100.0
  jtfc:
    # [A] w_c = 3 x each joint's natural frequency: the torque loop closes above the joint's own
    # mode (the point of JTFC1's pole placement) with 0.5 ms of latency leaving ~20 deg of phase.
    bandwidth_ratio: 3.0
    reference_pose_deg: [0.0, 24.8, 0.0, 89.2]   # the reference pose (exercise.natural_frequencies)
    # J3 held by a motor-side PD in every experiment [R] sec. V-A2 (our reading; see
    # control/joint_torque.hpp): 8 Hz with the motor and link inertia (~0.5 kg m^2), damping 0.7.
    hold_kp_nm_per_rad: [0.0, 0.0, 1200.0, 0.0]
    hold_kd_nms_per_rad: [0.0, 0.0, 35.0, 0.0]
    # [A] eq. (18)'s 0 < alpha < 1, JTFC1 only: 0.7 (transparency, 3 people: alpha 0.5 / 0.7 at
    # 90 deg/s leave J1 0.65 / 0.37 N m; 0.9 goes unstable at rest).
    alpha: 0.7
    kalman:
      # [A] the person's torque may change by ~0.5 N m in 5 ms: V_l = 0.5^2 / 0.005 = 50
      link_torque_psd: 50.0
      disturbance_psd: 50.0     # [A] friction switching at reversals, likewise
      # reading noise 0.05 N m (1 sigma) plus the 14-bit step (0.024 N m)^2 / 12, and margin for
      # the crosstalk's slow wander: (0.1 N m)^2
      torque_variance: [0.01, 0.01, 0.01, 0.01]
      # the encoder's step 7.7e-6 rad: q^2 / 12 = 4.9e-12 rad^2
      encoder_variance: [4.9e-12, 4.9e-12, 4.9e-12, 4.9e-12]
    acceleration:
      # [A] The estimate alpha feeds back must not follow the command: eq. (13)'s model
      # acceleration (tau_m + tau_s) / J_m does, within the tick, and fed back through
      # -alpha M^ q''^ it closed an algebraic loop that shook the arm at rest from alpha ~0.2 on
      # (with a variance of 0.09 (rad/s^2)^2). It keeps a variance that leaves it almost no
      # weight; the estimate is then the encoder's through the observer's ~6 Hz third-order
      # bandwidth, (jerk_psd / encoder_variance)^(1/6) = 36 rad/s: well above the 0.1-0.3 Hz
      # movements, well below the joints' 18-40 Hz modes.
      jerk_psd: 0.01
      model_variance: 1.0e6

