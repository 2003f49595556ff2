# The main job: train PPO on the default task (Exoped-v2: a patient and a speed command per
# episode) on a short budget in the batched env, evaluate it against the baselines on
# held-out episodes and write the report (table, interquartile means, curves, plots, videos).
#   python scripts/main_job.py --config configs/main.yaml
train:
  config: ppo_exoped.yaml            # relative to this file
  overrides:
    total_timesteps: 200000          # about 2-3 min on 2 cores
    train.checkpoint_freq: 50000
    train.eval_freq: 40000
    train.eval_episodes: 10
evaluate:
  env: null                          # the training env
  policies: [gait_library, scaling, constant, experiment1, experiment2]
  episodes: 20
  seed: 2000000                      # the learning study's test seeds: unseen in training
  which: best
  video: true
out: results/main
