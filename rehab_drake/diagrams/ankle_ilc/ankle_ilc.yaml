# Paper 001, Fig. 10: a three-degree-of-freedom exercise (heave z, pitch beta, roll gamma)
# over 15 repetitions on the 3-PRS with the patient's foot, desired force zero.
# Every field of AnkleIlcScenario (rehab_drake/diagrams/ankle_ilc/scenario.py) with its default.
amplitude: [0.03, 0.15, 0.2]
repetition_time: 8.0
dmp:
  alpha_z: 25.0
  alpha_x: 2.0
  alpha_px: 0.5
  alpha_py: 0.0
  time_step: 0.01
  repetitions: 15
n_basis: 50
ilc:
  gain: [0.0001, 0.001, 0.0025]
  threshold: [5.0, 3.0, 1.5]
  max_correction: [0.05, 0.2, 0.2]
  n_basis: 20
  alpha_x: 2.0
  width_scale: 0.75
  ridge: 1.0e-06
  hold_repetitions: 0
  restore_steps: 4
  time_step: 0.01
foot:
  side: right
  body_mass: 75.0
  body_height: 1.75
  dorsiflexion_range: 0.43720497762457955
  plantarflexion_range: 0.7273659657686368
  inversion_range: 0.31852258848896514
  eversion_range: 0.23561944901923448
  dorsiflexion_moment: 34.1
  plantarflexion_moment: 48.1
  inversion_moment: 33.1
  eversion_moment: 40.1
  shape: 5.0
  injured: false
  injured_range_fraction: 0.5
  ankle_damping: 0.5
  foot_com_forward: 0.05
  foot_com_down: 0.03
  knee_weight_share: 0.5
  knee_vertical_stiffness: 500.0
  knee_horizontal_stiffness: 3000.0
  knee_torsion_stiffness: 5.0
  knee_force_damping: 100.0
  knee_torque_damping: 0.5
sensor:
  time_step: 0.01
  tare: true
  tare_samples: 10
  tare_start: 0.1
  noise_std: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  cutoff_hz: 1.0
joint_control:
  pid:
    gains:
    - actuator: leg1_prismatic
      kp: 200000.0
      kd: 4000.0
      ki: 1000000.0
    - actuator: leg2_prismatic
      kp: 200000.0
      kd: 4000.0
      ki: 1000000.0
    - actuator: leg3_prismatic
      kp: 200000.0
      kd: 4000.0
      ki: 1000000.0
    integral_limit: 300.0
    time_step: 0.01
estop:
  alpha_z: 25.0
  tau: 3.0
  alpha_g: 7.5
  handback_time: 1.0
  arrive_tol: 1.0e-05
  arrive_tol_velocity: 0.0001
  time_step: 0.01
button_presses: []
settle_time: 1.5
max_duration: 0.0
plant_config:
  time_step: 0.005
  use_sampled_output_ports: true
  penetration_allowance: 0.001
  stiction_tolerance: 0.0001
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: sap
  sap_near_rigid_threshold: 1.0
  contact_surface_representation: polygon
  adjacent_bodies_collision_filters: true
simulator_config:
  integration_scheme: runge_kutta3
  max_step_size: 0.1
  accuracy: 0.0001
  use_error_control: true
  start_time: 0.0
  target_realtime_rate: 0.0
  publish_every_time_step: false
visualization:
  lcm_bus: default
  publish_period: 0.03333333333333333
  publish_illustration: true
  default_illustration_color:
    rgba: [0.9, 0.9, 0.9, 1.0]
  publish_proximity: false
  default_proximity_color:
    rgba: [0.8, 0.0, 0.0, 1.0]
  initial_proximity_alpha: 0.5
  publish_contacts: false
  publish_inertia: false
  enable_meshcat_creation: true
  delete_on_initialization_event: true
  enable_alpha_sliders: false
random_seed: 0
safety:
  enabled: true
  region: lower_leg
  stop_fraction: 0.8
  rate_limit: 0.1
  stale_time: 0.1
  rest_time: 3.0
  time_step: 0.01
workspace_margin: 0.01     # m inside the prismatic joints' limits
faults: []                 # sensor faults (SensorFault: type, onset, duration, magnitude, channels)
