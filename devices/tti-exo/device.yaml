# TTI-Exo upper-limb exoskeleton, one arm (Ugurlu et al. 2015). Every value names its source:
#   [U]  Ugurlu 2015 (../shared/seeds/002_*.txt), table, section or equation given
#   [HD] Harmonic Drive FHA-C mini series manual, specification table of FHA-14C-100
#   [W]  Winter, Biomechanics and Motor Control of Human Movement (1990/2009), Table 4.1
#   [A]  assumption, reason given
# See docs/TTI_EXO.md for the equations and the experiments.
name: tti-exo
description: Encoder-only upper-limb exoskeleton arm (shoulder + elbow flexion, sagittal plane), Ugurlu et al. 2015

kinematics:
  model: model.xml          # MJCF; joint order = actuator order (shoulder, elbow)
  ee_site: ee               # the hand (wrist end of the forearm link)
  task_axes: xz             # sagittal plane: x forward, z up (gravity along -z)

actuation:
  # Torque-command interface: the drives' inner torque loop [U] sec. II; the drive measures
  # neither current nor torque, so the controller only has encoders.
  command: torque
  # Not used with a torque interface (no current is commanded or measured); FHA-14C-100 states
  # 15 N m/A at the output [HD], i.e. 0.15 N m/A at the motor.
  torque_constant_nm_per_a: [0.15, 0.15]
  transmission: gear
  gear_ratio: [100.0, 100.0]              # [U] Table II
  # Jm: [HD] inertia moment (GD^2/4) of FHA-14C-100 at the output 0.215 kg m^2, i.e.
  # 0.215 / 100^2 = 2.15e-5 kg m^2 at the motor; reflected Jm = 0.215 kg m^2 per joint.
  rotor_inertia_kgm2: [2.15e-5, 2.15e-5]
  rated_torque_nm: [0.28, 0.28]           # motor side: 28 N m continuous at the joint [U] Table II
  peak_torque_nm: [0.75, 0.75]            # motor side: 75 N m peak at the joint [U] Table II; the torque loop saturates here
  # [A] First-order inner torque loop of the drive; 200 Hz closed-loop bandwidth is typical of
  # such servo drives and is well above the 1 kHz controller's useful bandwidth.
  current_loop_bandwidth_hz: [200.0, 200.0]

sensing:
  # [U] Table II: 800 000 pulses/rev incremental encoder resolution, stated at the output
  # (2000 p/rev motor encoder [HD] x 4 edges x gear 100): 7.85e-6 rad per count.
  encoder_counts_per_rev: [800000, 800000]
  encoder_location: joint
  current_noise_std_a: [0.0, 0.0]         # no current measurement [U] sec. II
  current_resolution_a: [0.0, 0.0]
  control_period_s: 0.001                 # [U] sec. II: 1 ms sampling time
  physics_timestep_s: 0.001               # simulation step (1 kHz)
  # Measurement-to-actuation latency, a whole number of physics steps. [A] 0 (the zero-order
  # hold only) is the setting the default results were established with; a real bus adds one
  # or more cycles: e.g. --set sensing.latency_s=0.001. Not yet robust on this device at > 0.
  latency_s: 0.0

# The simulated robot's truth. Controllers never read this block.
plant:
  mass_scale: 1.0          # truth = the mass distribution of model.xml
  friction:
    # Default truth from [U] eq. (9)-(10): shoulder +0.368 + 0.067 v, -(0.236 + 0.056 |v|);
    # elbow +0.355 + 0.078 v, -(0.225 + 0.068 |v|)  [N m, N m s/rad].
    # As mean and asymmetry: positive = mean (1 + a), negative = mean (1 - a).
    coulomb: [0.302, 0.290]                       # (0.368+0.236)/2, (0.355+0.225)/2
    viscous: [0.0615, 0.073]                      # (0.067+0.056)/2, (0.078+0.068)/2
    direction_asymmetry: [0.218543, 0.224138]     # 0.066/0.302, 0.065/0.290
    viscous_direction_asymmetry: [0.089431, 0.068493]  # 0.0055/0.0615, 0.005/0.073
    # [A] Stribeck dip near zero speed, read off Fig. 5 ("Stribeck effect"): the data rise to
    # about 1.5 x the fitted line's intercept below ~0.1 rad/s.
    stribeck_ratio: [1.5, 1.5]
    stribeck_velocity: [0.05, 0.05]               # rad/s [A]
    bristle_stiffness: [2000.0, 2000.0]           # N m/rad, LuGre sigma0 [A]: ~0.3 mrad pre-sliding at breakaway
    bristle_damping: [30.0, 30.0]                 # N m s/rad, LuGre sigma1 [A]: damped pre-sliding mode
  # The Coulomb level along the travel: x (1 + A sin(2 pi q / wavelength + phase)). [A] 5 %,
  # twice per wave-generator turn (the flexspline's two-lobe engagement): 2 pi / (2 x 100) rad.
  friction_ripple:
    amplitude: [0.05, 0.05]
    wavelength: [0.0314159, 0.0314159]   # rad
  # Warm-up [A]: [HD] shows no-load running torque falling markedly with temperature; here
  # Coulomb -8 %, viscous -15 % over the first minutes, time constant 10 min.
  warmup:
    coulomb_drop: 0.08
    viscous_drop: 0.15
    time_constant_s: 600.0
  # Motor cogging: none simulated. Through the 100:1 gear a motor's 24 periods per turn are
  # 2400 per joint turn, 2400 Hz at the 2 pi rad/s limit: the 1 kHz physics step cannot resolve
  # it (it would alias into a bias; `rehab check` refuses that). At the joint it is a fast,
  # small (0.2 % of rated: 0.056 N m) torque the link inertia filters out; the friction ripple
  # above carries the position dependence a harmonic drive has.
  cogging:
    amplitude_nm: [0.0, 0.0]
    periods_per_rev: [24, 24]
  # Unit-to-unit spread (each seed draws one unit; half-widths of uniform draws, x scale).
  # Every value [A]: typical manufacturing tolerances, none stated in [U].
  variation:
    scale: 1.0                # 0 = every seed is the nominal unit above
    body_mass: 0.05           # link and actuator masses +-5 %
    body_com: 0.10            # centre-of-mass offsets +-10 %
    body_inertia: 0.10        # rotational inertias +-10 %
    rotor_inertia: 0.05       # reflected rotor inertia +-5 %
    torque_constant: 0.03     # the drive's torque gain +-3 % (its torque loop is calibrated)
    coulomb: 0.15             # Coulomb level +-15 % per joint and direction (gear preload, grease)
    viscous: 0.15             # viscous level +-15 % per joint and direction
    current_offset_a: [0.0, 0.0]     # no current measurement on this device

# The controller's own model: what a real controller would be given. Differs from the plant.
model:
  mass_scale: 1.03          # [A] CAD masses of the moulded links and actuators off by +3 %
  # Catalogue friction, used only where no identification is given (the tti-exo experiments
  # use the ramp-identified friction). [A] a round no-load running torque of the order [HD]
  # states for this size, not the values [U] eq. (9)-(10) identified.
  friction:
    coulomb: [0.3, 0.3]     # N m
    viscous: [0.07, 0.07]   # N m s/rad

safety:
  max_force_n: 1.0                      # prismatic joints (none on this device)
  max_torque_nm: 60.0                   # [A] below the 75 N m peak [U] Table II
  max_joint_velocity: [6.2832, 6.2832]  # 2 pi rad/s [U] Table II
  joint_position_min: [-0.1745, 0.0873] # -10 deg, 5 deg [U] Table I
  joint_position_max: [2.0071, 2.0944]  # 115 deg, 120 deg [U] Table I
  max_effort_rate: [20000.0, 20000.0]  # N m/s [A] 20 N m per 1 ms tick (a third of the range): a step beyond is a fault
  watchdog_s: 0.02                      # [A] 20 control periods (libfranka's 20 missed 1 ms cycles)
  max_deadline_misses: 20               # [A] as libfranka
  safe_state: damped_stop               # [A] the wearer's arm is not dropped: effort -D qd
  stop_damping: [5.0, 5.0]              # N m s/rad [A]
  max_interaction_force_n: 80.0         # [A] hand force (a controller's estimate), not stated in [U]

controller:
  velocity_filter_hz: 32.0      # [U] sec. III-B: joint velocity low-pass
  accel_filter_hz: 4.8          # [U] sec. III-B: approximate differentiation for acceleration
  dob_cutoff_hz: 30.0           # DOB filter f of eq. (6)-(7) as a torque estimator [A] (not stated in [U])
  # Second pole of the estimator (our addition, see estimation/disturbance_observer.hpp) [A]:
  # equal to f: a critically damped second-order Q filter, which cuts the encoder-quantization
  # noise of J_m s^2 q about 3x against a first-order Q for the same lag. 0 = plain eq. (6).
  dob_noise_filter_hz: 30.0
  friction_deadband_rad_s: 0.01 # |v| below this: no friction compensation (eq. 11-12 at v = 0) [A]
  # PID of the passive task (Fig. 8), designed on the DOB's nominal plant Jm: natural frequency
  # 8 Hz, damping 0.7 (kp = Jm w^2, kd = 2 zeta Jm w), integral at w/5 [A]; the same gains for
  # 'pid' and 'proposed' [U] sec. IV-C.
  pid:
    # DOB filter when fed back (Fig. 8) [A]: ~19 x the PID's 8 Hz. The wearer's arm (and a
    # hand-held load when weighing it) make the true inertia 3-7 x J_m; the DOB's effective
    # inertia (J s + J_m f)/(s + f) then adds phase lag at the PID crossover unless f is far
    # above it (at 20-40 Hz: a lightly damped 8 Hz mode after reversals; with 5 kg, instability).
    dob_cutoff_hz: 150.0
    kp: [540.0, 540.0]          # N m/rad
    ki: [5400.0, 5400.0]        # N m/(rad s)
    kd: [15.0, 15.0]            # N m s/rad
  # Virtual spring-damper of the patient-active task, eq. (13) [A]: [U] sec. IV-C leaves the
  # values to each participant; damping low but not zero.
  spring:
    stiff_k: [15.0, 12.0]       # N m/rad
    soft_k: [7.0, 5.5]          # N m/rad
    b: [0.5, 0.4]               # N m s/rad

identification:
  # Ramp identification [U] sec. III-D: each joint alone swept at constant speeds (position
  # ramps), both directions; the other joint held. Steady-speed samples only.
  speeds_rad_s: [0.03, 0.06, 0.1, 0.2, 0.4, 0.7, 1.0, 1.5, 2.0]
  min_travel_rad: 0.12          # each sweep covers at least this
  sweep_time_s: 1.5             # ... and at most this long at speed (travel = speed x time)
  max_travel_rad: 1.4           # 2 rad/s: 0.1 s of samples centred on the sweep centre
  accel_rad_s2: 20.0            # speed changes at this acceleration
  settle_s: 0.25                # samples from this after reaching the speed to this before braking
  # [A] A window covers whole periods of the harmonic drive's friction ripple, known from the
  # gear: two per wave-generator turn, 2 pi / (2 x 100) rad at the joint.
  friction_period_rad: [0.0314159, 0.0314159]
  # Centre of each joint's sweeps, and where each joint is held while the other is swept [A]:
  # chosen so that the swept joint's gravity torque changes a lot over the sweep (sin(q1) over
  # 0.05..1.15 rad; sin(q1+q2) through pi for the elbow), which separates the model's gravity
  # error (kappa) from the direction-dependent stiction. The elbow is held nearly straight
  # (0.15 rad) while the shoulder sweeps: the shoulder's gravity is then one sinusoid,
  # m1 c1 sin q1 + m2 (L1 sin q1 + c2 sin(q1 + 0.15)), so one scale kappa absorbs a unit's
  # per-body mass and centre-of-mass errors. With the elbow bent (1.1 rad) the forearm's term
  # has another phase, a per-body error changes the shape, and over the sweep the remainder
  # looks like a direction asymmetry (shoulder stiction off by up to 14 % at p95 over 50 units).
  sweep_centre_rad: [0.6, 1.0]
  held_at_rad: [1.9, 0.15]
  kp: [2000.0, 1500.0]          # N m/rad, stiff position loop of the ramp controller
  ki: [20000.0, 15000.0]        # N m/(rad s)
  kd: [40.0, 30.0]              # N m s/rad
  # The first calibration step [A]: the drives' torque gains (delivered / datasheet torque per
  # command; a unit's differ by plant.variation.torque_constant) from a dithered position hold,
  # empty and then with a known mass fixed at the hand, no wearer. The ramps above then run
  # through the calibrated drives. A 5 kg bench weight in the weighing posture gives each drive
  # 10-20 N m of known torque; two dither cycles per hold average the friction out.
  drive_gain:
    mass_kg: 5.0
    hold_deg: [30.0, 90.0]
    dither_deg: 1.0
    dither_hz: 1.0
    settle_s: 1.0
    average_s: 2.0

exercise:
  passive:                      # [U] sec. IV-C: sine of 5 deg amplitude at 0.3 Hz
    amplitude_deg: 5.0
    frequency_hz: 0.3
    centre_deg: [35.0, 60.0]
    duration_s: 10.0
  active:                       # metronome-paced up-down against the virtual spring
    rest_deg: [35.0, 60.0]      # spring rest = initial position [U] sec. IV-B1
    # Intended motion rest + A sin(2 pi t / P) [A]: up and down about the rest, as the wearer's
    # torque in Fig. 11 swings about zero; the amplitudes give Fig. 11's torque range with the
    # springs below (stiff about +-6 N m, soft about +-3 N m).
    amplitude_deg: [25.0, 30.0]
    period_s: 3.0               # one up-down cycle per 3 s metronome period [A] (Fig. 11: ~2 cycles in 6 s)
    cycles: 3
  assist:                       # dumbbell lift, [U] sec. IV-C, Fig. 9
    low_deg: [10.0, 30.0]
    high_deg: [40.0, 100.0]
    move_time_s: 1.5            # up, hold, down, hold paced by the metronome [A]
    hold_time_s: 0.5
    cycles: 3
    load_kg: 5.0                # [U] 5 kg dumbbell
    # [U] sec. IV-C: Case 2 (--mode gravity) compensates the gravity of the robot and the tip
    # weight, Case 3 the robot's and the tip's full dynamics and friction; neither the wearer's
    # arm. [A] Our full mode also carries the arm's weight (population table at the stated body
    # mass); false gives the paper's Case 3.
    full_carries_arm_weight: true
  weigh:                        # --estimate-load: tare and weigh holds (with a small dither)
    hold_deg: [30.0, 90.0]
    dither_deg: 1.0
    dither_hz: 1.0
    settle_s: 1.0
    average_s: 2.0

# Simulated wearer (src/human/wearer.cpp).
subject:
  body_mass_kg: 75.0            # stated body mass (the controller knows it) [A]
  # Winter [W]: segment mass / body mass, CoM / segment length from the proximal joint,
  # radius of gyration about the CoM / segment length. Segment lengths = the exo's links.
  upper_arm: {mass_fraction: 0.028, com_fraction: 0.436, gyration_fraction: 0.322}
  forearm_hand: {mass_fraction: 0.022, com_fraction: 0.682, gyration_fraction: 0.468}
  # Person-to-person variation by seed (1 sigma, relative) [A].
  # One person from trial to trial [A]: the relaxed posture shifts by up to +-2 deg and the
  # relaxed tone by +-10 % (uniform), so two trials of one person do not cancel exactly.
  variation: {segment_mass: 0.08, segment_com: 0.05, impedance: 0.15, strength: 0.15,
              trial_rest_deg: 2.0, trial_tone: 0.1}
  # Relaxed arm (passive task): joint stiffness and damping around a resting posture [A]
  # (order of published passive elbow/shoulder stiffness, a few N m/rad).
  passive_stiffness_nm_per_rad: [4.0, 2.5]
  passive_damping_nms_per_rad: [0.6, 0.3]
  rest_deg: [10.0, 30.0]
  # Anatomical range of motion (shoulder flexion, elbow flexion) [A] typical adult values
  # (shoulder -60..180 deg, elbow 0..150 deg): the limits of a run without the exoskeleton.
  range_min_deg: [-60.0, 0.0]
  range_max_deg: [180.0, 150.0]
  # Active movement: muscle torque = K (q_int - q) + B (qd_int - qd) + learned feedforward
  # (integral of the error) [A]: stiffness of voluntary tracking tens of N m/rad.
  active_stiffness_nm_per_rad: [60.0, 40.0]
  active_damping_nms_per_rad: [10.0, 4.0]
  feedforward_gain_nm_per_rad_s: [100.0, 60.0]
  # Maximum voluntary torque, flexion [A] typical adult values; effort = RMS(muscle torque)/this.
  max_voluntary_torque_nm: [70.0, 65.0]
