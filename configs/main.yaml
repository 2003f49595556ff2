# The main job: train the setup the study chose for the default task (Exoped-v2: a patient
# and a speed command per episode): PPO deciding once per stride (configs/study3/
# ppo_stride.yaml), on a short budget in the batched env; evaluate it against the baselines
# on held-out episodes (the tick interface, asked once per stride) and write the report
# (table, interquartile means, curves, plots, videos).
#   python scripts/main_job.py --config configs/main.yaml
train:
  config: study3/ppo_stride.yaml     # relative to this file
  overrides:
    total_timesteps: 8192            # strides: 8 rollouts of 16 envs x 64 strides
    train.time_limit: null           # the step budget ends it, not the clock
    train.checkpoint_freq: 4096
    train.eval_freq: 4096
    train.eval_episodes: 10
evaluate:
  env: null                          # the training env
  policies: [gait_library, speed_matched_library, scaling, constant, experiment1, experiment2]
  episodes: 20
  seed: 2000000                      # the learning study's test seeds: unseen in training
  which: best
  video: true
out: results/main
