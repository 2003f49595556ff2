# Residual PPO on the obstacle course (ExopedObstacles-v2): the agent learns a correction of
# the obstacle_aware baseline's actions; the env gets clip(baseline + 0.3 * agent, -1, 1),
# 0.05 for the step time (exoped_rl/agents/residual.py). Training starts from a gait that already
# walks and crosses, so exploration costs few falls; the agent learns what the hand-written
# landing rule misses.
#   python train.py --config configs/ppo_obstacles_residual.yaml
# Model selection (fixed before the run that README reports as run 3): the best of 20
# evaluations, each 20 episodes on held-out seeds (1000000+), is the model that is tested on
# seeds 0-19. Runs 1 and 2 chose on 5 episodes per evaluation, which proved too noisy.
# 999,424 = 244 PPO rollouts of 2 x 2048 steps: training ends inside the 1M budget.
algo: ppo
seed: 1
total_timesteps: 999424
env:
  id: ExopedObstacles-v2
  kwargs_file: env/exoped_obstacles.yaml
  kwargs: {}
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
