# Study 3's pilot on the obstacle task (docs/learning_protocol.md, docs/study3_pilot.md): the
# setups of configs/study3/ on ExopedObstacles-v2 with its env kwargs file, the residuals over
# obstacle_aware; training seed 0, 900 s each, two side by side:
#   exoped-study run configs/studies/study3_pilot_obstacles.yaml --num-cpus 2 --no-report
name: study3_pilot_obstacles
out: results/study3/pilot/ExopedObstacles-v2
configs:
  - name: ppo_stride
    config: ../study3/ppo_stride.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml]
  - name: sac_stride_residual
    config: ../study3/sac_stride_residual.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml, env.residual.base=obstacle_aware]
  - name: ppo_stride_residual
    config: ../study3/ppo_stride_residual.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml, env.residual.base=obstacle_aware]
  - name: ppo_tick_residual
    config: ../study3/ppo_tick_residual.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml, env.residual.base=obstacle_aware]
  - name: tqc_stride_residual
    config: ../study3/tqc_stride_residual.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml, env.residual.base=obstacle_aware]
  - name: crossq_stride_residual
    config: ../study3/crossq_stride_residual.yaml
    set: [env.kwargs_file=../env/exoped_obstacles.yaml, env.residual.base=obstacle_aware]
envs: [ExopedObstacles-v2]
seeds: [0]
budget:
  total_timesteps: 20000000  # the largest config's; the wall-clock limit ends every run first
  time_limit: 900
validation:
  seed: 1000000
  episodes: 10
resources:
  cpus: 1
  threads: 1
retries: 0
