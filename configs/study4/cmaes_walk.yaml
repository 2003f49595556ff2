# Study 4, the six-minute walk: CMA-ES on paired episodes (exoped_rl.search, algo: cmaes) over
# distance_gait (the per-height constant gait of the farthest walk test), the context policy of
# configs/study4/cmaes_context.yaml (with the walk test's context entries) on a budget a 360 s
# episode allows: a population of 8, every
# candidate on the same 2 training walk tests: 8 x 2 = 16 envs, 16 x 18,000 = 288,000 env ticks
# a generation. Trained on distance (heat, overload and effort weights 0; the drives' limits
# stay physical). Checkpoints and validation (5 walk tests) every 2 generations.
#   python train.py --config configs/study4/cmaes_walk.yaml --set seed=1
algo: cmaes
seed: 0
total_timesteps: 200000000   # env ticks; the wall-clock limit ends a run first
env:
  id: ExopedWalkTest-v1
  kwargs_file: ../env/exoped_walk_test.yaml
  kwargs: {decision: stride, heat_weight: 0, overload_weight: 0, effort_weight: 0}
  n_envs: 16
  vec_env: batched
  residual: {base: distance_gait, scale: 0.3}
normalize: {obs: false, reward: false}   # the policy keeps its own statistics
hyperparams:
  popsize: 8
  sigma0: 0.05
  episodes: 2
  # the context entries the walk test observes (it has no speed command and no walking
  # speed entry), and its clock: what pacing the windings' heat over six minutes needs
  features: [pilot_height, pilot_mass, torso_pitch, pelvis_velocity, winding_temperature,
             elapsed_time]
train:
  checkpoint_freq: 576000
  keep_checkpoints: 2
  eval_freq: 576000
  eval_episodes: 5
  eval_seed: 1000000
  eval_at_start: true
  time_limit: 900
  progress_bar: false
  device: cpu
  torch_threads: 1
