# A tiny sweep for trying the cluster set-up (docs/cluster.md): four trials of the smoke
# config, Optuna's TPE over three PPO keys, ASHA after 512 env steps, validation episodes only.
#   exoped-study tune configs/studies/tiny_sweep.yaml
name: tiny_sweep
out: results/sweeps/tiny
config: ../smoke.yaml
env: Exoped-v2
seed: 0
budget:
  total_timesteps: 2048
validation:
  seed: 1000000
  episodes: 1
space:
  hyperparams.learning_rate: {loguniform: [1.0e-5, 1.0e-3]}
  hyperparams.n_epochs: {randint: [1, 4]}
  policy.activation_fn: {choice: [tanh, relu]}
trials: 4
search:
  seed: 0
scheduler:
  grace_period: 512
  reduction_factor: 2
resources:
  cpus: 1
  threads: 1
retries: 1
