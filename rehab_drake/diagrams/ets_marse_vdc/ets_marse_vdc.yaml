# Paper 002 on the ETS-MARSE: Fig. 10, the passive square of Table 2 under VDC.
# Every field of EtsMarseVdcScenario (rehab_drake/diagrams/ets_marse_vdc/scenario.py) with its default.
experiment: passive
controller: vdc
square:
  segment_time: 2.0
  approach_time: 1.5
  hold_time: 0.5
arm:
  body_mass: 75.0
  scale: 1.0
vdc:
  lambda_gain: 10.0
  k_s: [30.0, 30.0, 30.0, 0.5, 0.5, 0.5]
  k_a: 20.0
  rho: [5000.0, 50.0, 50.0, 50.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
  rho_a: [100.0, 1.0, 10.0, 1.0]
  coulomb_velocity: 0.01
  bound_fraction: 0.9
  length_scale: 0.1
  friction_max: 1.0
  check_physical_validity: true
  time_step: 0.001
pid:
  gains:
  - actuator: joint_1
    kp: 4700.0
    kd: 300.0
    ki: 9400.0
  - actuator: joint_2
    kp: 4700.0
    kd: 300.0
    ki: 9400.0
  - actuator: joint_3
    kp: 1000.0
    kd: 21.0
    ki: 2000.0
  - actuator: joint_4
    kp: 3100.0
    kd: 200.0
    ki: 6200.0
  - actuator: joint_5
    kp: 300.0
    kd: 11.0
    ki: 600.0
  - actuator: joint_6
    kp: 300.0
    kd: 11.0
    ki: 600.0
  - actuator: joint_7
    kp: 300.0
    kd: 11.0
    ki: 600.0
  integral_limit: 10.0
  time_step: 0.001
computed_torque_kp: 100.0
computed_torque_kd: 20.0
admittance_units: degree
high_help:
  stiffness: [0.05, 0.06, 0.06, 0.05, 0.02, 0.02, 0.02]
  damping: [5.0, 1.0, 5.0, 10.0, 5.0, 5.0, 5.0]
  mode: assistive
  time_step: 0.001
  gain_log_rate: 1.0
  mode_blend_time: 0.5
  limit_margin: 0.0
low_help:
  stiffness: [0.1, 0.12, 0.1, 0.1, 0.04, 0.04, 0.04]
  damping: [5.0, 1.0, 5.0, 10.0, 5.0, 5.0, 5.0]
  mode: assistive
  time_step: 0.001
  gain_log_rate: 1.0
  mode_blend_time: 0.5
  limit_margin: 0.0
band:
  stiffness: 50.0
  rest_length: 0.25
  damping: 1.0
  p_WAnchor: [0.45, 0.55, 0.78]
sensor:
  time_step: 0.001
  tare: false
  tare_samples: 1
  tare_start: 0.0
  noise_std: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
walls:
  mode: 1
  line_start: [0.33, -0.05, 0.32]
  line_end: [0.45, -0.05, 0.32]
  offset: 0.1
  push_start: 1.0
  push_overshoot: 0.15
  release_time: 6.0
  continue_time: 8.0
  wait_time: 3.0
  return_time: 2.0
  ready_time: 3.0
  duration: 12.0
  user:
    stiffness: 100.0
    damping: 60.0
    max_force: 10.0
    ramp_time: 0.5
  contact_tolerance: 1.0e-06
comparison:
  subjects: 6
  spread: 0.3
  controllers: [vdc, pid, computed_torque]
duration: 0.0
time_step: 0.001
log_period: 0.01
plant_config:
  time_step: 0.001
  use_sampled_output_ports: true
  penetration_allowance: 0.001
  stiction_tolerance: 0.0001
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: lagged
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

safety:                    # the protective-stop supervisor on the joint command (enabled: false: the bare loop)
  enabled: true
  region: hand
  stop_fraction: 0.8
  rate_limit: 2.0
  stale_time: 0.05
  rest_time: 2.0
  time_step: 0.001
workspace_margin: 0.02     # rad inside the joints' limits
faults: []                 # sensor faults (SensorFault: type, onset, duration, magnitude, channels)
