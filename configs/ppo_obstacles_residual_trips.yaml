# Residual PPO on the obstacle course, trained with trips weighted 3x (trip_penalty 15 in
# the training env, 5 in ExopedObstacles-v2): configs/ppo_obstacles_residual.yaml otherwise.
# Its run 3 beat both baselines on return but tripped more than the best constant gait
# (5.8 against 4.7), so the training reward asks for fewer trips; evaluation is on the
# registered env (evaluate.py --env-kwargs configs/env/exoped_obstacles.yaml).
# Model selection (fixed before the run, README's run 4): the best of the evaluations, each
# 20 episodes on held-out seeds (1000000+) of the training env (trip penalty 15), is tested
# on seeds 0-19 of the registered env.
#   python train.py --config configs/ppo_obstacles_residual_trips.yaml
algo: ppo
seed: 1
total_timesteps: 999424
env:
  id: ExopedObstacles-v2
  kwargs_file: env/exoped_obstacles.yaml
  kwargs:
    trip_penalty: 15.0     # x3 of the registered env's 5 (a training reward only)
  n_envs: 16
  vec_env: batched      # one process, one batched tick (subproc, dummy: one env per copy)
  residual:
    base: obstacle_aware
    scale: 0.3             # action units: up to +-0.15 m of Ls and +-2.7 cm of Hs
    step_time_scale: 0.05  # and +-0.09 s of ts (a ts change re-plans the stride: costly)
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
policy:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation_fn: tanh
  log_std_init: -1.5     # std 0.22 of the residual at the start: 3.3 cm of Ls, 2 mm of Hs
hyperparams:
  learning_rate: 3.0e-4
  n_steps: 256          # x 16 envs: a rollout of 4096 steps
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
train:
  checkpoint_freq: 50000
  keep_checkpoints: 3
  eval_freq: 50000
  eval_episodes: 20
  eval_seed: 1000000
  progress_bar: true
  device: cpu
  torch_threads: 1
