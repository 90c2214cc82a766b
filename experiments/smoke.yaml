# CI smoke training: a few iterations on a handful of envs (checks the pipeline, learns nothing).
name: smoke
clusters: 1
num_envs: 8
iterations: 3
runner:
  num_steps_per_env: 8
  save_interval: 2
lr_final_fraction: 0.5     # exercise the learning-rate decay (3e-4 → 1.5e-4 by the last iteration)
algorithm:
  schedule: fixed
  num_learning_epochs: 1
  num_mini_batches: 2
  amp_cfg:
    discriminator: pfnn
    hidden_dims: [32, 32]
    batch_size: 64
    replay_size: 512
    disc_steps: 1
actor:
  hidden_dims: [32, 32]
critic:
  hidden_dims: [32, 32]
update_threads: 1
validate_every: 1          # exercise the validation / keep-best path (experiments/validation.py)
validation_targets: 4
env:
  action_offset: rest
  action_scale: 1.5
  action_rate_weight: 0.05
  goal_gate: latch
  rest_sigma_m: 0.1
  rest_after_point: true
