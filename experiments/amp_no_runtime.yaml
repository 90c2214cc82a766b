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
  action_offset: rest      # ours: a = 0 holds the rest pose; the action spans each joint's reach in the clips (docs/learner.md)
  action_scale: 1.5
  action_rate_weight: 0.05 # ours: −0.05·(‖Δa‖² + ‖Δ²a‖²) in r_G, against chatter at the control rate (docs/learner.md)
  random_start_fraction: 0.5  # half the episodes start at a random clip time (hybrid reference-state init)
actor:
  distribution_cfg:          # fixed, small action noise (AMP practice; a learned σ grew into chatter: docs/learner.md)
    class_name: GaussianDistribution
    init_std: 0.1
    learn_std: false
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: mlp
