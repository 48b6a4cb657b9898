# Across papers: paper 000's self-paced gate on paper 001's 3-PRS with an injured foot.
# Every field of AnkleSelfPacedScenario (rehab_drake/diagrams/ankle_self_paced/scenario.py) with its default.
amplitude: [0.0, 0.0, 0.3]
duration: 8.0
rdmp:
  K: 1.0
  D: 2.0
  alpha_x: 2.0
  time_step: 0.01
  nu_max: 1.0
n_basis: 200
gate:
  z_lim: 5.0
  c1: 0.05
  c2: 0.01
  c3: 0.005
  c4: 0.001
  nu0: 1.0
  time_step: 0.01
  one_sided: true
  fault_excess: 5.0
  sigma_floor: 0.01
  max_nu_step: 0.2
n_demonstrations: 5
n_components: 16
moment_spread: 0.05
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
  tare_start: 0.0
  noise_std: [0.03, 0.03, 0.03, 0.5, 0.5, 0.5]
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
stage3_duration: 30.0
plant_config:
  time_step: 0.002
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
random_seed: 0
visualization:             # Drake's VisualizationConfig: stage 3's recording
  publish_period: 0.03333333333333333   # s: 30 frames per second
  publish_proximity: false
  publish_contacts: false
  publish_inertia: false
# the protective stop (SafetySupervisor) between the RDMP's joint command and the joint
# control: the force on the foot [Fx, Fy, Fz] against ISO/TS 15066's lower-leg limit
# (130 N), the stop at 80 % of it; on a stop the platform comes to its rest pose in 2 s
safety:
  enabled: true
  region: lower_leg
  force_limit: null        # N: null takes the region's limit
  stop_fraction: 0.8
  rate_limit: 0.1          # m/s per slider (the exercise's fastest: 0.015 m/s)
  stale_time: 0.1          # s
  sensor_range: null       # no saturation check (the sensor's range is not modelled)
  rest_time: 2.0           # s
  time_step: 0.01
workspace_margin: 0.01     # m inside the prismatic joints' limits
faults: []                 # sensor faults (SensorFault: type, onset, duration, magnitude, channels)
