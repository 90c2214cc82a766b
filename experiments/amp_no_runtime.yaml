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
  start_ramp_s: 0.3         # session 32: the PD target blends from the start pose over 0.3 s: no first-step kick (peak accel p95 59 → 25 m/s²), accel 2.01× → 1.18× GT-NN's, r_pt 0.497 → 0.533 (paper 0.56; one seed; docs/learner.md)
algorithm:
  amp_cfg:
    discriminator: mlp
