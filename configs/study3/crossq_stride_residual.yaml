# Study 3 pilot: CrossQ (sb3-contrib: SAC with batch-normalised critics, no target networks)
# deciding once per stride, as a residual on the gait library; its authors' settings
# (learning rate 1e-3, Adam beta1 0.5 is sb3-contrib's default there, policy delay 3),
# critics narrowed from 2048 to 512 units for this CPU.
#   python train.py --config configs/study3/crossq_stride_residual.yaml --set seed=1
algo: crossq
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
  net_arch: {pi: [256, 256], qf: [512, 512]}
hyperparams:
  learning_rate: 1.0e-3
  buffer_size: 200000
  learning_starts: 256
  batch_size: 256
  gamma: 0.95
  train_freq: 1
  gradient_steps: -1
  policy_delay: 3
  ent_coef: auto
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
