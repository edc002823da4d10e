# CBM-Motus (Zollo et al. 2011). Every value names its source:
#   [Z]  Zollo 2011 (../shared/seeds/000_*.txt), section or equation given
#   [A]  assumption, reason given
name: cbm-motus
description: Planar Cartesian end-effector robot (2 prismatic axes, belt drive), Zollo et al. 2011

kinematics:
  model: model.xml          # MJCF; joint order = actuator order
  ee_site: ee               # end-effector (handle) site
  task_axes: xy             # task-space plane: the horizontal plane

actuation:
  command: current                        # the controller commands motor current [A]
  torque_constant_nm_per_a: [0.19, 0.19]  # [Z] sec 4, eq. (9), motor datasheet
  transmission: pulley                    # joint force = motor torque / R
  pulley_radius_m: [0.025, 0.025]         # [Z] sec 2.1
  gear_ratio: [1.0, 1.0]                  # direct drive, no reduction [Z] sec 2.1
  # I_m + 6 I_p [Z] eq. (3). [A] 1.8e-4 kg m^2 rotor (BM250-class DC servo) + 6 aluminium pulleys
  # of 1.6e-5 kg m^2: 2.76e-4 kg m^2 -> I/R^2 = 0.4416 kg, so m + I/R^2 = 2.026 kg [Z] sec 3.1.
  rotor_inertia_kgm2: [2.76e-4, 2.76e-4]
  rated_torque_nm: [2.0, 2.0]             # [Z] sec 2.1 (80 N rated force)
  peak_torque_nm: [5.0, 5.0]              # [Z] sec 2.1 (200 N peak force); current saturates here
  # [A] First-order current loop of the digital servo amplifier (8 kHz servo loop [Z] sec 6.1);
  # 400 Hz closed-loop bandwidth is typical of such drives.
  current_loop_bandwidth_hz: [400.0, 400.0]

sensing:
  # [A] 4096-line quadrature encoder on the motor shaft: 16384 counts/rev -> 9.6 um per count.
  encoder_counts_per_rev: [16384, 16384]
  encoder_location: motor                 # counts are per motor revolution
  current_noise_std_a: [0.01, 0.01]       # [A] servo-amplifier current monitor noise (1 sigma)
  current_resolution_a: [0.002, 0.002]    # [A] current monitor quantization step
  control_period_s: 0.01                  # [Z] sec 6.1: robot control time step 10 ms
  physics_timestep_s: 0.001               # simulation step (1 kHz)
  # Measurement-to-actuation latency, a whole number of physics steps. [A] 0 (the zero-order
  # hold only) is the setting the default results were established with; a real bus adds one
  # or more cycles: e.g. --set sensing.latency_s=0.001.
  latency_s: 0.0

# The simulated robot's truth. Controllers never read this block.
plant:
  mass_scale: 1.0          # scale of the MJCF masses (truth = CAD values of model.xml)
  friction:
    # LuGre model per joint (see src/sim/friction.cpp). Coulomb level = static friction [Z] eq. (11).
    coulomb: [2.02, 2.43]           # N, mean of the two directions
    viscous: [3.42, 4.59]           # N s/m, [Z] eq. (16)
    # Direction dependence: positive-direction values x (1 + a), negative x (1 - a).
    # [A] a few percent; Zollo eq. (22) shows larger free-motion currents towards x- and y-.
    direction_asymmetry: [-0.03, -0.04]
    viscous_direction_asymmetry: [-0.03, -0.04]   # the same for the viscous level [A]
    stribeck_ratio: [1.0, 1.0]      # breakaway / Coulomb; 1 = no Stribeck dip [Z] gives none
    stribeck_velocity: [0.005, 0.005]  # m/s
    bristle_stiffness: [2.0e4, 2.0e4]  # N/m, LuGre sigma0 [A]: 0.1 mm pre-sliding at breakaway
    bristle_damping: [150.0, 150.0]    # N s/m, LuGre sigma1 [A]: well damped pre-sliding mode
  # The Coulomb level along the travel: x (1 + A sin(2 pi x / wavelength + phase)). [A] 5 %
  # once per pulley turn (pulley run-out and belt tension vary once per revolution): the
  # wavelength is the pulley circumference 2 pi R = 0.157 m, R from [Z] sec 2.1.
  friction_ripple:
    amplitude: [0.05, 0.05]
    wavelength: [0.157, 0.157]    # m
  # [A] Friction falls as the drive warms up over the first minutes of operation (lubricant
  # viscosity falls with temperature): Coulomb -5 %, viscous -10 %, time constant 10 min.
  warmup:
    coulomb_drop: 0.05
    viscous_drop: 0.10
    time_constant_s: 600.0
  # [A] Motor cogging (torque ripple) of a low-cogging servo motor: 0.2 % of the 2 N m rated
  # torque ([Z] sec 2.1), 24 periods per revolution: 0.16 N peak at the handle, 6.5 mm apart.
  cogging:
    amplitude_nm: [0.004, 0.004]
    periods_per_rev: [24, 24]
  # Unit-to-unit spread (each seed draws one unit; half-widths of uniform draws, x scale).
  # Every value [A]: typical manufacturing tolerances, none stated in [Z].
  variation:
    scale: 1.0                # 0 = every seed is the nominal unit above
    body_mass: 0.05           # cart and bar masses +-5 % (machining, fasteners, cabling)
    body_com: 0.10            # centre-of-mass offsets +-10 %
    body_inertia: 0.10        # rotational inertias +-10 %
    rotor_inertia: 0.05       # rotor + pulley inertia +-5 % (datasheet tolerance)
    torque_constant: 0.05     # Kt +-5 % (DC motor datasheets state +-10 % worst case)
    coulomb: 0.15             # Coulomb level +-15 % per joint and direction (belt tension, alignment)
    viscous: 0.15             # viscous level +-15 % per joint and direction
    current_offset_a: [0.01, 0.01]   # current-monitor offset +-10 mA (amplifier offset drift)

# The controller's own model: what a real controller would be given. Differs from the plant.
model:
  mass_scale: 1.05          # [A] CAD masses off by +5 %, as a real model is
  # Catalogue friction: what a designer would assume before any calibration, used only where
  # no calibration is given (the experiments calibrate first). [A] round values of the order of
  # a belt-driven linear axis's no-load force (2 N) and damping (4 N s/m); not the identified
  # values, which the calibration measures on each unit.
  friction:
    coulomb: [2.0, 2.0]     # N
    viscous: [4.0, 4.0]     # N s/m

# Safety supervisor limits [Z] sec 6.2: torques, velocities and displacements monitored.
safety:
  max_force_n: 50.0                    # [Z] sec 2.1: software force limit
  max_torque_nm: 5.0                   # revolute joints (none on this device)
  max_joint_velocity: [1.0, 1.0]       # m/s [A] patient motions are < 0.4 m/s [Z] sec 6.2
  joint_position_min: [-0.25, -0.25]   # m, 0.5 x 0.5 m workspace [Z] sec 2.1
  joint_position_max: [0.25, 0.25]     # m
  max_effort_rate: [2000.0, 2000.0]     # N/s [A] 20 N per 10 ms tick (40 % of the range): a step beyond is a fault
  watchdog_s: 0.05                     # [A] 5 control periods: a lost 10 ms packet is tolerated, a 100 ms blackout is not
  max_deadline_misses: 5               # [A] 50 ms of missed 10 ms deadlines
  safe_state: torque_off               # [Z] sec 6.2: the system is disabled (backdrivable, planar: nothing falls)
  max_interaction_force_n: 50.0        # [Z] sec 2.1: 50 N, held to the force-from-current estimate

controller:
  kp: [100.0, 100.0]        # N/m   [Z] Fig. 9, Table 3
  kd: [10.0, 10.0]          # N s/m [Z] Fig. 9, Table 3
  desired_mass_kg: 0.0      # M_d of eq. (20); 0 = the model's own apparent mass (no inertia shaping)
  friction_compensation: true
  # Low-pass on the encoder velocity [A]: 40 Hz, 1 ms of lag at 10 ms ticks. One encoder count
  # per tick is 0.96 mm/s, 0.02 N through the damping (Lambda / M_d) K_D = 21 N s/m of M_d = 1
  # kg; the lag costs more: the damping acts on an old velocity and takes (Lambda / M_d) K_D x
  # lag off the mass the hand feels (`rehab apparent-mass`; 20 Hz: 4 ms, 1.5 % more).
  velocity_filter_hz: 40.0
  # The velocity of the compensation [A]: `reference` (the reference velocity while it moves,
  # else the estimate) or `measured` (the estimate always, as eq. (18) writes f_s(q, q'));
  # RESULTS.md shows both. The estimate is a 10 ms encoder difference through 20 Hz: it comes
  # late, and has no sign at rest, where Coulomb friction matters most.
  friction_velocity: reference
  # Its dead band with `measured` [A]: 2 encoder counts per tick. A clock move (minimum jerk,
  # 0.14 m in 2 s) gets its full Coulomb push 0.09 s after it starts and keeps it until 0.09 s
  # before it stops; with the 5 counts of the rest band below that is 0.14 s at each end, and
  # the clock error 4.8-5.4 mm instead of 1.5-2.1 mm (seeds 1-2).
  friction_measured_deadband_mps: 0.002
  friction_sign_band_mps: 0.002   # ramp of sign() on the reference velocity
  # No Coulomb push from the velocity estimate below this speed (5 encoder counts per tick).
  friction_velocity_deadband_mps: 0.005
  # Online friction adaptation (ours, docs/FRICTION.md), off by default as in the paper. [A] The
  # Coulomb level follows the loop's correcting force with a 0.2 s time constant while the
  # reference moves that way (gamma_c = 5 /s: caught up within the first tenth of a 2 s move);
  # the viscous level ten times slower at the clock's 0.13 m/s peak speed (gamma_v = 0.5 /
  # 0.13^2 = 30 /m^2), since along one move sgn(v) and v rise and fall together and only the
  # spread of speeds tells them apart; neither faster than 2 N/s or 5 N s/m per s (a collision or
  # a push is not friction), both within 0.5-2 x the calibration.
  friction_adaptation: false
  friction_adaptation_gains:
    coulomb_per_s: 5.0
    viscous_per_m2: 30.0
    coulomb_slew: 2.0
    viscous_slew: 5.0
    min_factor: 0.5
    max_factor: 2.0

exercise:
  clock:
    centre_m: [0.0, 0.0]    # P1, the workspace centre
    radius_m: 0.14          # [A] distance P1 to P2..P9 (workspace half-width 0.25 m)
    move_time_s: 2.0        # [Z] sec 4: point-to-point motion lasting 2 s
    hold_time_s: 0.5        # pause at the target and back at P1

# Simulated person holding the handle (used by experiments with a subject).
subject:
  stiffness_n_per_m: [150.0, 150.0]   # [A] relaxed arm endpoint stiffness
  damping_ns_per_m: [10.0, 10.0]      # [A]
  hand_mass_kg: 0.0                   # mass added at the handle

# Power-on calibration (Zollo sec. 4 and 6.1; docs/CALIBRATION.md). Procedure settings only: the
# procedure measures everything else (it never reads the plant block).
calibration:
  static_friction:                  # smallest current that starts motion, eq. (9)-(11)
    trials: 10                      # [Z] sec 4: N = 10 trials
    confidence: 0.95                # [Z] eq. (10): alpha = 0.05
    workspace_fraction: 0.6         # [A] trial points uniform in the central 60 % of each joint range
    coarse_rate_a_per_s: 0.2        # [A] first ramp: finds the breakaway current roughly
    fine_start_fraction: 0.8        # [A] second ramp starts at 80 % of the first result ...
    fine_rate_a_per_s: 0.02         # [A] ... and climbs slowly: overshoot < 0.01 A at detection
    # [A] motion = encoder speed over 10 ticks above 2 mm/s (21 counts in 0.1 s). A speed, not a
    # displacement: the bristles' pre-sliding creep (0.1-0.3 mm) would cross a displacement
    # threshold early, but on the fine ramp it stays below 1 mm/s until F is within 1 % of breakaway.
    motion_speed_mps: 0.002
  viscous_friction:                 # least squares on constant-velocity trials, eq. (12)-(16)
    trials: 20                      # [Z] sec 4: 20 trials
    window_s: 1.0                   # [Z] sec 4: each 1 s, sampled at the 10 ms control period
    # [A] A window covers whole pulley turns (2 pi R = 0.157 m, R [Z] sec 2.1): friction that
    # repeats once per turn then averages out instead of biasing F_v (a slow trial's 1 s covers
    # a quarter turn, so without this the ripple seen by slow and fast trials differs).
    friction_period: [0.157, 0.157]
    speed_min_mps: 0.04             # [A] trial speeds spread over [min, max], both directions;
    speed_max_mps: 0.25             #     0.25 m/s keeps the 0.35 m run inside the workspace
    ramp_s: 0.25                    # [A] smooth acceleration to the trial speed
    settle_s: 0.15                  # [A] bristle and loop transients die out before the window
  force_current:                    # force/current relation, eq. (22)-(23), thresholds sec. 6.2
    moves: 500                      # [Z] sec 6.1: 500 point-to-point moves
    masses_kg: [0.0, 0.2, 0.4, 1.0, 2.0]  # [Z] sec 6.1: free motion and four hanging masses
    directions: 8                   # [A] Fig. 6a: radial moves, 45 degrees apart
    move_distance_m: 0.08           # [A] short moves (CI time); 0.1 m/s mean speed
    move_time_s: 0.8                # [A]
    pause_s: 0.1                    # [A] rest between moves
    settle_s: 0.4                   # [A] the PD takes up the hanging load before the first move
    # [A] Low-pass of the estimator's corrected current (10 ms ticks). Its lag (11 ms) is felt
    # when h(I) is fed back (M_d < Lambda, `rehab apparent-mass`); 20 Hz would halve it but lets
    # the encoder-difference acceleration's noise out of the free-motion band (phantom forces of
    # ~3 N in free motion on the clock).
    current_filter_hz: 10.0
    motion_band_mps: 0.005          # [A] |velocity| that counts as motion (5 counts per tick)
  tracking:                         # joint PD + model inverse dynamics of the calibration moves
    bandwidth_hz: 3.0               # [A] stiff enough to carry 2 kg (2.4 cm lag), stable at 10 ms
    damping_ratio: 0.7              # [A]
  force_sensor:                     # the rig's six-axis F/T sensor (JR3) on the handle [Z] sec 6.1
    resolution_n: 0.01              # [Z] sec 6.1
    full_scale_n: 100.0             # [Z] sec 6.1
    noise_std_n: 0.02               # [A] a few counts of noise
    filter_hz: 30.0                 # [Z] sec 6.1: first-order Butterworth low-pass, 30 Hz
    mass_kg: 0.30                   # [Z] sec 6.1: the sensor's mass rides on the handle

# The ranges the therapist console offers (`rehab serve`, docs/CONSOLE.md). [A] With the handle's
# apparent mass of about 2 kg ([Z] sec. 3.1) and the 10 ms control period: K_P = 2000 N/m puts the
# closed loop's natural frequency at 5 Hz (w T = 0.32, far inside the sampled loop's stability),
# and K_D = 60 N s/m keeps the damper's step K_D T / M at 0.3 (the velocity estimate's lag adds
# to it). The defaults of the controller block, 100 N/m and 10 N s/m, lie inside.
console:
  kp_range_n_per_m: [0.0, 2000.0]
  kd_range_ns_per_m: [0.0, 60.0]
