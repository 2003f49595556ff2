algo: tqc
total_timesteps: 2000000
seed: 0
env:
  id: ExopedObstacles-v2
  kwargs_file: null
  kwargs:
    step_length_range: [0.0, 1.0]
    n_obstacles: 6
    obstacle_height_range: [0.02, 0.05]
    obstacle_spacing_range: [1.2, 2.4]
    first_obstacle_range: [0.6, 1.0]
    obstacle_depth: 0.1
    n_obstacles_observed: 2
    trip_penalty: 5.0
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
    speed_command_range: [0.1, 0.3]
    speed_command_period: [3.0, 6.0]
    stop_probability: 0.2
    speed_filter_time: 1.0
    tracking_weight: 1.0
    tracking_width: 0.1
    smoothness_weight: 0.01
    jerk_scale: 10.0
    effort_weight: 0.0002
    heat_weight: 0.05
    overload_weight: 0.05
    slip_weight: 2.0
    fall_penalty: 50.0
    fall_height: 0.75
    max_pitch: 0.6
    reset_noise_scale: 0.01
  n_envs: 4
  vec_env: batched
  max_episode_steps: null
  residual: {base: obstacle_aware, scale: 0.3, step_time_scale: null}
normalize: {obs: true, reward: false, clip_obs: 10.0, clip_reward: 10.0}
policy:
  net_arch:
    pi: [256, 256]
    qf: [256, 256]
  activation_fn: relu
  log_std_init: null
  ortho_init: null
  n_critics: null
hyperparams: {lr_schedule: constant, warmup: base, warmup_std: 0.05, initial_std: 0.1,
  actor_delay: 1000, learning_rate: 0.0003, buffer_size: 200000, learning_starts: 256,
  batch_size: 256, tau: 0.005, gamma: 0.95, train_freq: 1, gradient_steps: -1, action_noise: null,
  replay_buffer_kwargs: null, optimize_memory_usage: false, n_steps: 1, ent_coef: auto,
  target_update_interval: 1, target_entropy: auto, top_quantiles_to_drop_per_net: 2,
  use_sde: false, sde_sample_freq: -1, use_sde_at_warmup: false, stats_window_size: 100}
train: {checkpoint_freq: 2000, keep_checkpoints: 1, eval_freq: 2000, eval_episodes: 10,
  eval_seed: 1000000, eval_at_start: true, time_limit: 900.0, progress_bar: false,
  device: cpu, torch_threads: 1, log_interval: 1, verbose: 1}
