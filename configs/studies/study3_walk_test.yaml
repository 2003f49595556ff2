# Study 3's six-minute walk task as a study file (docs/learning_protocol.md, "The six-minute
# walk task" and its amendment): the pilot's TQC over fastest_gait trained on the walk
# test's distance (heat, overload and effort weights 0: the variant "distance"), training
# seeds 0-4, 900 s each, two side by side, then kept in the repository:
#   exoped-study run configs/studies/study3_walk_test.yaml --num-cpus 2 --no-report
#   exoped-study keep configs/studies/study3_walk_test.yaml --into docs/study3/runs --commit
# The test is the walk tests of evaluate.py --protocol 6mwt, not this file's report.
name: study3_walk_test
out: results/studies/study3_walk_test
configs:
  - name: tqc_stride_residual_distance
    config: ../study3/tqc_stride_residual.yaml
    set:
      - env.kwargs_file=../env/exoped_walk_test.yaml
      - env.residual.base=fastest_gait
      - hyperparams.gamma=0.99
      - train.eval_freq=1000
      - env.kwargs.heat_weight=0
      - env.kwargs.overload_weight=0
      - env.kwargs.effort_weight=0
envs: [ExopedWalkTest-v1]
seeds: [0, 1, 2, 3, 4]
budget:
  total_timesteps: 2000000  # strides; the wall-clock limit ends a run first
  time_limit: 900
validation:
  seed: 1000000
  episodes: 5
resources:
  cpus: 1
  threads: 1
retries: 0
