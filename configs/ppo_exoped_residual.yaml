# Residual PPO on level ground (Exoped-v2): the agent learns a correction of the best
# constant gait of the grid search (exoped-gaits grid, README: Ls 0.8 m, Hs 0.06 m,
# ts 0.7 s); the env gets clip(gait + 0.3 * agent, -1, 1), 0.05 for the step time
# (exoped_rl/agents/residual.py).
#   python train.py --config configs/ppo_exoped_residual.yaml
algo: ppo
seed: 0
total_timesteps: 500000
env:
  id: Exoped-v2
  kwargs_file: env/exoped.yaml
  kwargs: {}
  n_envs: 16
  vec_env: batched      # one process, one batched tick (subproc, dummy: one env per copy)
  residual:
    base: constant:step_length=0.8,clearance=0.1,step_time=1.2
    scale: 0.3             # action units: up to +-0.12 m of Ls and +-2.7 cm of Hs
    step_time_scale: 0.05  # and +-0.09 s of ts (a ts change re-plans the stride: costly)
normalize:
  obs: true
  reward: true
  clip_obs: 10.0
  clip_reward: 10.0
policy:
  net_arch: {pi: [128, 128], vf: [128, 128]}
  activation_fn: tanh
  log_std_init: -1.5     # std 0.22 of the residual at the start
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
  eval_freq: 25000
  eval_episodes: 3
  eval_seed: 1000000
  progress_bar: true
  device: cpu
  torch_threads: 1
