# Tiny run for tests: a few hundred steps, short episodes, in-process envs.
algo: ppo
seed: 0
total_timesteps: 256
env:
  id: Exoped-v2
  kwargs: {}
  n_envs: 2
  vec_env: dummy
  max_episode_steps: 50
normalize:
  obs: true
  reward: true
policy:
  net_arch: [32, 32]
hyperparams:
  n_steps: 64
  batch_size: 64
  n_epochs: 2
train:
  checkpoint_freq: 128
  keep_checkpoints: 2
  eval_freq: 128
  eval_episodes: 1
  progress_bar: false
  verbose: 0
