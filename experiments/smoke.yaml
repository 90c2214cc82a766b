# CI smoke training: a few iterations on a handful of envs (checks the pipeline, learns nothing).
name: smoke
clusters: 1
num_envs: 8
iterations: 3
runner:
  num_steps_per_env: 8
  save_interval: 2
algorithm:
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
