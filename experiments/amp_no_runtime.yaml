# AMP without runtime information (paper §AMP): no phase input, MLP discriminator, one policy, and
# the paper's r_G at every step (no goal gate, no rest reward).
extends: recipes/amp.yaml   # the shipped recipe: action space, PPO (docs/learner.md)
name: amp_no_runtime
clusters: 1
env:
  goal_gate: none
  rest_sigma_m: 0.0
  rest_after_point: false
  phase_input: false
algorithm:
  amp_cfg:
    discriminator: mlp
