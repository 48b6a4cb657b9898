# Paper 003, sections 4.1-4.5: H-MAN path control with adaptive impedance and trajectory
# learning; mode zero | assistive | resistive, controller adaptive | fixed.
# Every field of HmanPathScenario (rehab_drake/diagrams/hman_path/scenario.py) with its default.
study: single
trials:
  count: 5
  stiffness_spread: 0.25
  period_spread: 0.05
  phase_spread: 0.05
  disturbance_spread: 0.5
mode: assistive
controller: adaptive
cycles: 20
amplitude: 0.1
omega: 6.283185307179586
fixed_speed_factor: 1.07
impedance:
  kp: [300.0, 300.0]
  kd: [100.0, 100.0]
  theta_k: 1000.0
  theta_d: 1000.0
  k_max: 2000.0
  d_max: 200.0
  k_rate_max: 1000.0
  d_rate_max: 100.0
  time_step: 0.001
learner:
  phi: 0.004
  period: 1.0
  desired_force: 0.0
  time_step: 0.001
  max_offset: 0.05
  divergence_factor: 1.2
  divergence_cycles: 2
  divergence_min_force: 0.5
  on_divergence: restore
  lowpass_harmonics: 30
  wrap_fade: 0.1
  sign_as_printed: false
  path_tolerance: 1.0e-06
human:
  stiffness_x: 200.0
  stiffness_y: 200.0
  phase: -0.1
  offset: [0.01, 0.0]
  sign_as_printed: false
disturbance:
  k_d1_x: 30.0
  k_d1_y: 30.0
  k_d2_x: 3.0
  k_d2_y: 3.0
model_mass: 2.0
model_damping: 5.0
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
safety: {enabled: true, region: hand, stop_fraction: 0.8, rate_limit: 2.0, stale_time: 0.05, rest_time: 2.0, time_step: 0.01}
workspace_margin: 0.02     # m inside the x, y joints' limits
stop_time: 0.25            # s for a protective stop to bring the reference to rest
faults: []                 # sensor faults on f_h (SensorFault: type, onset, duration, magnitude, channels)
