experiment:
  name: moglow
  model: moglow
  steps: 2000
  batch_size: 32
  seed: 0
  learning_rate: 0.001
  warmup_steps: 200
  min_learning_rate: 0.0001
  validate_every: 100
  validation_targets: 64
  patience: 0
  threads: 2
  temperature: 1.0
  moglow:
    flow_steps: 8
    hidden: 128
    history: 10
    lookahead: 10
    data_dropout: 0.6
    pose_noise: 0.02
  windows: {}
  dataset: null
moglow:
  pose_dim: 18
  control_dim: 4
  history: 10
  lookahead: 10
  flow_steps: 8
  hidden: 128
  lstm_layers: 2
  data_dropout: 0.6
  pose_noise: 0.02
windows:
  fps: 20.0
  window_s: 6.0
  step_s: 0.5
  lead_pad_s: 1.0
  padded_s: 8.0
  tail_s: 1.0
