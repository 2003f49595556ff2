# Study 4, round 2: study 3's TQC residual per stride with its start repaired
# (exoped_rl.train.warm_start): the warm-up steps walk the library (zero residual plus noise of
# std 0.05) instead of uniform actions, the actor starts at a std of 0.1, and it waits
# 1,000 gradient steps for the critic. Otherwise configs/study3/tqc_stride_residual.yaml.
#   python train.py --config configs/study4/tqc_warm.yaml --set seed=1
algo: tqc
seed: 0
total_timesteps: 2000000   # strides; the wall-clock limit ends a run first
env:
  id: Exoped-v2
  kwargs_file: ../env/exoped.yaml
  kwargs: {decision: stride}
  n_envs: 4
  vec_env: batched
  residual: {base: gait_library, scale: 0.3}
normalize:
  obs: true
  reward: false
policy:
  net_arch: {pi: [256, 256], qf: [256, 256]}
  activation_fn: relu
hyperparams:
  learning_rate: 3.0e-4
  buffer_size: 200000
  learning_starts: 256
  batch_size: 256
  tau: 0.005
  gamma: 0.95
  train_freq: 1
  gradient_steps: -1
  ent_coef: auto
  target_entropy: auto
  top_quantiles_to_drop_per_net: 2
  warmup: base
  warmup_std: 0.05
  initial_std: 0.1
  actor_delay: 1000
train:
  checkpoint_freq: 2000
  keep_checkpoints: 1
  eval_freq: 2000
  eval_episodes: 10
  eval_seed: 1000000
  eval_at_start: true
  time_limit: 900
  progress_bar: false
  device: cpu
  torch_threads: 1
