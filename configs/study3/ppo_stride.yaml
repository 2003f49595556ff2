# Study 3 pilot: PPO deciding once per stride (decision: stride), from scratch (no residual:
# the zero action is the middle of each range, a slow walk). An env step
# is a stride (about 1-4 s), so gamma is per stride: 0.95 looks about 20 strides ahead.
#   python train.py --config configs/study3/ppo_stride.yaml --set seed=1
algo: ppo
seed: 0
total_timesteps: 2000000   # strides; the wall-clock limit ends a pilot run first
env:
  id: Exoped-v2
  kwargs_file: ../env/exoped.yaml
  kwargs: {decision: stride}
  n_envs: 16
  vec_env: batched
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
policy:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation_fn: tanh
  log_std_init: -1.0       # std 0.37 of the actions at the start (action units)
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 64              # x 16 envs: 1024 strides per rollout
  batch_size: 256
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
train:
  checkpoint_freq: 4096
  keep_checkpoints: 2
  eval_freq: 4096
  eval_episodes: 10
  eval_seed: 1000000
  eval_at_start: true
  time_limit: 900
  progress_bar: false
  device: cpu
  torch_threads: 1
