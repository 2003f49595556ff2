# Study 3 pilot: SAC deciding once per stride, as a residual on the gait library. Four
# batched envs; one gradient step per transition (gradient_steps -1 with train_freq 1:
# as many as the vector step collected). Few uniform-random warm-up steps: the zero action
# is already a walking gait.
#   python train.py --config configs/study3/sac_stride_residual.yaml --set seed=1
algo: sac
seed: 0
total_timesteps: 2000000
env:
  id: Exoped-v2
  kwargs_file: ../env/exoped.yaml
  kwargs: {decision: stride}
  n_envs: 4
  vec_env: batched
  residual: {base: speed_matched_library, scale: 0.3}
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
