algo: cmaes
total_timesteps: 200000000
seed: 4
env:
  id: ExopedWalkTest-v1
  kwargs_file: null
  kwargs:
    speed_command_range: null
    test_duration: 360.0
    width: 480
    height: 480
    decision: stride
    max_episode_ticks: null
    pilot_height: null
    pilot_mass: null
    pilot_height_range: [1.55, 1.95]
    pilot_bmi_range: [18.5, 30.0]
    physics_dt: 0.001
    control_dt: 0.02
    step_length_range: [0.0, 0.9]
    clearance_range: [0.02, 0.2]
    step_time_range: [0.7, 4.0]
    peak_mode: exact
    min_remaining: 0.2
    parameter_updates: tick
    kp: 4000.0
    ki: 4000.0
    kd: 400.0
    drive_limits: full
    ambient_temperature: 25.0
    ankle_stiffness: 800.0
    ankle_damping: 10.0
    torso_support: true
    arm_support: 0.15
    arm_damping: 20.0
    support_stiffness: 3000.0
    support_damping: 300.0
    friction: 1.0
    progress_weight: 1.0
    speed_command_period: [3.0, 6.0]
    stop_probability: 0.2
    speed_filter_time: 1.0
    tracking_weight: 1.0
    tracking_width: 0.1
    smoothness_weight: 0.01
    jerk_scale: 10.0
    effort_weight: 0
    heat_weight: 0
    overload_weight: 0
    slip_weight: 2.0
    fall_penalty: 50.0
    fall_height: 0.75
    max_pitch: 0.6
    reset_noise_scale: 0.01
  n_envs: 16
  vec_env: batched
  max_episode_steps: null
  residual: {base: distance_gait, scale: 0.3, step_time_scale: null}
normalize: {obs: false, reward: false, clip_obs: 10.0, clip_reward: 10.0}
policy: {net_arch: null, activation_fn: null, log_std_init: null, ortho_init: null,
  n_critics: null}
hyperparams:
  lr_schedule: constant
  warmup: uniform
  warmup_std: 0.05
  initial_std: null
  actor_delay: 0
  popsize: 8
  sigma0: 0.05
  episodes: 2
  obs_clip: 5.0
  features: [pilot_height, pilot_mass, torso_pitch, pelvis_velocity, winding_temperature,
    elapsed_time]
  init: zero
  init_episodes: 8
train: {checkpoint_freq: 576000, keep_checkpoints: 2, eval_freq: 576000, eval_episodes: 5,
  eval_seed: 1000000, eval_at_start: true, time_limit: 900.0, progress_bar: false,
  device: cpu, torch_threads: 1, log_interval: 1, verbose: 1}
