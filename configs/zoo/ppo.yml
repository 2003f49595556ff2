# RL Baselines3 Zoo hyperparameters for PPO on the Exoped envs (docs/rl_zoo.md):
#   python -m rl_zoo3.train --algo ppo --env Exoped-v2 --gym-packages exoped_env \
#       -conf configs/zoo/ppo.yml
# The same values as configs/ppo_exoped.yaml and configs/ppo_obstacles.yaml (see the comments
# there for why), in the zoo's format: keyed by env id, policy_kwargs as a Python expression
# (the zoo evaluates it with `nn` = torch.nn in scope), `normalize: true` = VecNormalize on
# observations and rewards with its default clips of 10 and the PPO gamma. The env kwargs are
# the constructor defaults, which equal configs/env/*.yaml; override with --env-kwargs.
# The zoo vectorises with DummyVecEnv (or --vec-env subproc): n_envs copies of the env, one
# tick each, not the project's batched exoped_rl.train.vec_env.ExopedVecEnv.
Exoped-v2: &exoped-ppo
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256  # x 16 envs: a rollout of 4096 steps
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: True
  sde_sample_freq: 50
  policy_kwargs: "dict(
                    log_std_init=-3.5,
                    activation_fn=nn.Tanh,
                    net_arch=dict(pi=[128, 128], vf=[128, 128])
                  )"

ExopedObstacles-v2:
  <<: *exoped-ppo
