# AMP base (paper §AMP base): MLP discriminator, phase input to the policy, one policy for all targets.
name: amp_base
iterations: 900             # per policy: ~3.7 M samples, ~7 min on 2 cores (docs/learner.md)
validate_every: 50          # keep the iteration whose gestures point and retract best (experiments/validation.py)
clusters: 1
env:
  goal_gate: ramp          # ours: r_G ramped in over the clip's raise, paid in the hold, not after (docs/learner.md)
  rest_sigma_m: 0.1        # ours: after the hold, reward the wrist back at rest (docs/learner.md)
  rest_after_point: true   # ours: that rest reward scaled by how well the hold pointed (docs/learner.md)
  phase_input: true
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: mlp
