# Study 4, round 2: learning from search, then augmented random search (exoped_rl.search,
# algo: ars, init: search): the policy first fitted to the hindsight search's per-stride
# offsets on 8 training episodes (their time inside the 900 s), then searched as ars_context: a linear
# residual with bias over the gait library, decided once per stride, reading the context
# (command, walking speed, patient, posture, the hottest windings). 8 directions, the 4 best
# kept, every candidate and its mirror on the same 4 training episodes: 2 x 8 x 4 = 64 envs.
# A generation is 64 episodes; checkpoints and validation every 4 generations.
#   python train.py --config configs/study4/ars_search.yaml --set seed=1
algo: ars
seed: 0
total_timesteps: 200000000   # env ticks; the wall-clock limit ends a run first
env:
  id: Exoped-v2
  kwargs_file: ../env/exoped.yaml
  kwargs: {decision: stride}
  n_envs: 64
  vec_env: batched
  residual: {base: gait_library, scale: 0.3}
normalize: {obs: false, reward: false}   # the policy keeps its own statistics
hyperparams:
  learning_rate: 0.02
  n_directions: 8
  n_top: 4
  noise_std: 0.05
  episodes: 4
  init: search
  init_episodes: 8
  features: [speed_command, walking_speed, pilot_height, pilot_mass, torso_pitch,
             pelvis_velocity, winding_temperature]
train:
  checkpoint_freq: 256000
  keep_checkpoints: 2
  eval_freq: 256000
  eval_episodes: 10
  eval_seed: 1000000
  eval_at_start: true
  time_limit: 900
  progress_bar: false
  device: cpu
  torch_threads: 1
