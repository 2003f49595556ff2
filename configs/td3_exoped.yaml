# TD3 on level ground (Exoped-v2).
#   python train.py --config configs/td3_exoped.yaml
algo: td3
seed: 0
total_timesteps: 500000
env:
  id: Exoped-v2
  kwargs_file: env/exoped.yaml   # the env kwargs (relative to this file)
  kwargs: {}                     # inline changes, these win
  n_envs: 1
  vec_env: dummy
normalize:
  obs: true
  reward: false
policy:
  net_arch: {pi: [256, 256], qf: [256, 256]}
  activation_fn: relu
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  action_noise: {kind: normal, sigma: 0.1}
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
train:
  checkpoint_freq: 25000
  keep_checkpoints: 2
  eval_freq: 25000
  eval_episodes: 3
  eval_seed: 1000000
  progress_bar: true
  device: cpu
  torch_threads: 1
