# AMP without runtime information (paper §AMP): no phase input, MLP discriminator, one policy, and
# the paper's r_G at every step (no goal gate, no rest reward).
extends: recipes/amp.yaml   # the shipped recipe: action space, PPO (docs/learner.md)
name: amp_no_runtime
clusters: 1
iterations: 1400            # one policy for every target: more samples than a cluster's (~5.7 M; session 12)
env:
  goal_gate: none
  rest_sigma_m: 0.0
  rest_after_point: false
  phase_input: false
algorithm:
  amp_cfg:
    discriminator: mlp
