# The main job: train the setup study 4 chose for the default task (Exoped-v2: a patient and a
# speed command per episode): CMA-ES on paired episodes over a linear residual on the gait
# library, decided once per stride (configs/study4/cmaes_context.yaml), on a short budget in
# the batched env (MuJoCo's batch on every core this process may use); evaluate it against
# the baselines on held-out episodes (the tick interface, asked once per stride) and write the
# report (table, interquartile means, curves, plots, videos).
#   exoped-job --config configs/main.yaml        (bash scripts/main.sh runs it)
train:
  config: study4/cmaes_context.yaml  # relative to this file
  overrides:
    total_timesteps: 2048000         # env ticks: 32 generations of 16 candidates x 4 episodes
    train.time_limit: null           # the tick budget ends it, not the clock
    train.checkpoint_freq: 256000
    train.eval_freq: 256000
    train.eval_episodes: 10
evaluate:
  env: null                          # the training env
  policies: [gait_library, speed_matched_library, scaling, constant, experiment1, experiment2]
  episodes: 20
  seed: 2000000                      # the learning study's test seeds: unseen in training
  which: best
  video: true
out: results/main
