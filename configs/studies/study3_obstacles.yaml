# Study 3's obstacle task as a study file (docs/study3.md, docs/learning_protocol.md): TQC
# deciding once per stride as a residual over obstacle_aware, training seeds 0-4, 900 s of
# wall-clock per run, model selection on the 10 validation episodes of seed 1,000,000, the
# report on the 100 test episodes of seeds 2,000,000-2,000,099 against the baselines. Each
# finished run's small outputs go into the repository with
#   exoped-study run configs/studies/study3_obstacles.yaml --num-cpus 2 --no-report
#   exoped-study keep configs/studies/study3_obstacles.yaml --into docs/study3/runs --commit
name: study3_obstacles
out: results/studies/study3_obstacles
configs:
  - name: tqc_stride_residual
    config: ../study3/tqc_stride_residual.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml, env.residual.base=obstacle_aware]
envs: [ExopedObstacles-v2]
seeds: [0, 1, 2, 3, 4]
budget:
  total_timesteps: 2000000  # strides; the wall-clock limit ends a run first
  time_limit: 900
validation:
  seed: 1000000
  episodes: 10
test:
  seed: 2000000
  episodes: 100
resources:
  cpus: 1
  threads: 1
retries: 0
