# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (8 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
name: amp_pfnn_8
iterations: 900             # per policy: ~3.7 M samples, ~7 min on 2 cores (docs/learner.md)
validate_every: 50          # keep the iteration whose gestures point and retract best (experiments/validation.py)
clusters: 8
env:
  goal_gate: ramp          # ours: r_G ramped in over the clip's raise, paid in the hold, not after (docs/learner.md)
  rest_sigma_m: 0.1        # ours: after the hold, reward the wrist back at rest (docs/learner.md)
  rest_after_point: true   # ours: that rest reward scaled by how well the hold pointed (docs/learner.md)
  phase_input: true
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: pfnn
