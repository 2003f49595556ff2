# PPO on level ground (Exoped-v2) choosing one gait per stride: the env takes an action on the
# first tick of each stride and holds it to the stride's end (parameter_updates: stride), so
# exploration noise never re-times a stride in mid-course. The second learning study's config
# (docs/learning_protocol.md, "Study 2").
#   python train.py --config configs/ppo_exoped_stride.yaml --set seed=1
algo: ppo
seed: 0
total_timesteps: 500000
env:
  id: Exoped-v2
  kwargs_file: env/exoped.yaml
  kwargs: {parameter_updates: stride}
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
  log_std_init: -3.5
hyperparams:
  learning_rate: 1.0e-4
  n_steps: 256          # x 16 envs: a rollout of 4096 steps
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 50
train:
  checkpoint_freq: 100000
  keep_checkpoints: 6
  eval_freq: 100000
  eval_episodes: 20     # one env per episode, seeds eval_seed + i (as the test episodes)
  eval_seed: 1000000
  progress_bar: true
  device: cpu
  torch_threads: 1
