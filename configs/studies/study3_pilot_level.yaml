# Study 3's pilot on the level-ground task (docs/learning_protocol.md, docs/study3_pilot.md):
# every setup of configs/study3/ on Exoped-v2, training seed 0, each run stopped by its
# config's 900 s of wall-clock, two side by side on one 2-core machine:
#   exoped-study run configs/studies/study3_pilot_level.yaml --num-cpus 2 --no-report
# (the pilot selects on validation episodes only: no test report). The budget is the largest
# config's (ppo_tick_residual's ticks); the wall-clock limit ends every run first.
name: study3_pilot_level
out: results/study3/pilot/Exoped-v2
configs:
  - {name: ppo_stride, config: ../study3/ppo_stride.yaml}
  - {name: sac_stride_residual, config: ../study3/sac_stride_residual.yaml}
  - {name: ppo_stride_residual, config: ../study3/ppo_stride_residual.yaml}
  - {name: ppo_tick_residual, config: ../study3/ppo_tick_residual.yaml}
  - {name: tqc_stride_residual, config: ../study3/tqc_stride_residual.yaml}
  - {name: crossq_stride_residual, config: ../study3/crossq_stride_residual.yaml}
envs: [Exoped-v2]
seeds: [0]
budget:
  total_timesteps: 20000000
  time_limit: 900
validation:
  seed: 1000000
  episodes: 10
resources:
  cpus: 1
  threads: 1
retries: 0
