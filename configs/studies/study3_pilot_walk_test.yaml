# Study 3's pilot on the six-minute walk task (docs/learning_protocol.md, "The six-minute walk
# task"): PPO and TQC deciding once per stride as residuals over fastest_gait on
# ExopedWalkTest-v1; gamma 0.99 (six minutes are about 400 strides, two winding time
# constants about 100 strides); five validation walk tests, evaluated every 3,072 strides
# (PPO) or 1,000 (TQC); training seed 0, 900 s each, side by side:
#   exoped-study run configs/studies/study3_pilot_walk_test.yaml --num-cpus 2 --no-report
name: study3_pilot_walk_test
out: results/study3/pilot/ExopedWalkTest-v1
configs:
  - name: ppo_stride_residual
    config: ../study3/ppo_stride_residual.yaml
    set:
      - env.kwargs_file=../env/exoped_walk_test.yaml
      - env.residual.base=fastest_gait
      - hyperparams.gamma=0.99
      - train.eval_freq=3072
  - name: tqc_stride_residual
    config: ../study3/tqc_stride_residual.yaml
    set:
      - env.kwargs_file=../env/exoped_walk_test.yaml
      - env.residual.base=fastest_gait
      - hyperparams.gamma=0.99
      - train.eval_freq=1000
envs: [ExopedWalkTest-v1]
seeds: [0]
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
