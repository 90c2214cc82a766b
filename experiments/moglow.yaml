# MoGlow (paper §Baselines; Henter et al. 2020), CPU-sized: K 8 Glow steps, 2-layer LSTM couplings of
# width 128, τ = 10 past poses, 0.5 s control look-ahead, data dropout 0.6; 20 fps, 6 s windows, 0.5 s step.
name: moglow
model: moglow
steps: 2000                 # ~13 min on 2 cores; the synthesised accuracy plateaus after ~1600 (docs/moglow.md)
batch_size: 32
learning_rate: 1.0e-3
warmup_steps: 200
min_learning_rate: 1.0e-4
validate_every: 100
patience: 0                 # no early stopping: the NLL overfits after step 300, the samples keep improving
validation_targets: 64      # gestures per validation, around the training targets (experiments/validation.py: one validator for every learner)
temperature: 1.0
moglow:
  flow_steps: 8
  hidden: 128
  history: 10
  lookahead: 10
  data_dropout: 0.6
  pose_noise: 0.02
