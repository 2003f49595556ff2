# Study 3's level-ground task as a study file (docs/study3.md, docs/learning_protocol.md): PPO
# deciding once per stride, training seeds 0-4, 900 s of wall-clock per run, model selection
# on the 10 validation episodes of seed 1,000,000, the report on the 100 test episodes of
# seeds 2,000,000-2,000,099 against the baselines. On one 2-core machine:
#   exoped-study run configs/studies/study3_level.yaml --num-cpus 2
name: study3_level
out: results/studies/study3_level
configs:
  - name: ppo_stride
    config: ../study3/ppo_stride.yaml
envs: [Exoped-v2]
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
retries: 2
