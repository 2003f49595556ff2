# Study 3 pilot: PPO acting every control tick (the default interface) as a residual on the
# gait library; the step time's residual kept small (a ts change in mid-stride re-times it).
#   python train.py --config configs/study3/ppo_tick_residual.yaml --set seed=1
algo: ppo
seed: 0
total_timesteps: 20000000  # ticks; the wall-clock limit ends a pilot run first
env:
  id: Exoped-v2
  kwargs_file: ../env/exoped.yaml
  kwargs: {}
  n_envs: 16
  vec_env: batched
  residual: {base: speed_matched_library, scale: 0.3, step_time_scale: 0.05}
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
policy:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation_fn: tanh
  log_std_init: -3.0       # gSDE (study 1's pilot chose -3.5 from scratch)
hyperparams:
  learning_rate: 1.0e-4
  n_steps: 256             # x 16 envs: 4096 ticks per rollout
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 50
train:
  checkpoint_freq: 100000
  keep_checkpoints: 2
  eval_freq: 100000
  eval_episodes: 10
  eval_seed: 1000000
  eval_at_start: true
  time_limit: 900
  progress_bar: false
  device: cpu
  torch_threads: 1
