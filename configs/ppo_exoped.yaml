# PPO on level ground (Exoped-v2): the default training config.
#   python train.py --config configs/ppo_exoped.yaml
# Exploration by generalized state-dependent noise (gSDE), re-sampled every 50 ticks (1 s,
# about one stride), instead of fresh Gaussian noise every tick: the gait parameters are
# re-chosen every 20 ms and tick-to-tick noise costs jerk (reward_smoothness) and falls
# while the planner smooths it away. log_std_init -3.5: action std about 0.2 at
# the start; learning rate 1e-4 and minibatches of 1024 keep PPO's steps small (approx KL).
algo: ppo
seed: 0
total_timesteps: 1000000     # the learning study's budget per run (docs/learning_protocol.md)
env:
  id: Exoped-v2
  # Env constructor kwargs, one to one: the defaults, updated by the
  # inline kwargs (which win), e.g.  kwargs: {fall_penalty: 20.0}
  kwargs_file: env/exoped.yaml
  kwargs: {}
  n_envs: 16
  vec_env: batched      # one process, one batched tick (subproc, dummy: one env per copy)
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
  checkpoint_freq: 200000
  keep_checkpoints: 3
  eval_freq: 100000
  eval_episodes: 50     # one env per episode, seeds eval_seed + i (as the test episodes)
  eval_seed: 1000000
  progress_bar: true
  device: cpu
  torch_threads: 1
