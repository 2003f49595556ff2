# A tiny study for trying the cluster set-up (docs/cluster.md): two configs x two seeds of the
# smoke config, 2,048 env steps each, a few test episodes against the gait library.
#   exoped-study run configs/studies/tiny.yaml
name: tiny
out: results/studies/tiny
configs:
  - ../smoke.yaml
  - name: smoke_lr1e-4
    config: ../smoke.yaml
    set: [hyperparams.learning_rate=1.0e-4]
envs: [Exoped-v2]
seeds: [0, 1]
budget:
  total_timesteps: 2048
validation:
  seed: 1000000
  episodes: 1
test:
  seed: 2000000
  episodes: 2
baselines: [gait_library]
resources:
  cpus: 1
  threads: 1
retries: 2
