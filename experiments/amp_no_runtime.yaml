# AMP base without the run-time (phase) input: the paper's ablation "AMP base no runtime".
name: amp_no_runtime
iterations: 900             # per policy: ~3.7 M samples, ~7 min on 2 cores (docs/learner.md)
validate_every: 50          # keep the iteration whose gestures point and retract best (experiments/validation.py)
clusters: 1
env:
  # the paper's r_G at every step: without the phase the policy has no clock, so a reward gated on the
  # clip's time is not a function of what it sees (with ramp + rest it never left rest: docs/learner.md)
  goal_gate: none
  phase_input: false
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: mlp
