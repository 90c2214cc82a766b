# AMP-pfnn with a single cluster (paper §AMP-pfnn, K = 1): amp_base with the phase-functioned
# discriminator, one policy for every target.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_1
clusters: 1
iterations: 1400            # one policy for every target: more samples than a cluster's (~5.7 M; session 12)
algorithm:
  amp_cfg:
    discriminator: pfnn
env:
  rest_settle_sigma_m: 0.1  # session 14, the one-policy variants only: once the clip is back, pay exp(−(d/0.1 m)²) (they stopped 12 cm short of rest; on the cluster policies it cost smoothness: docs/learner.md)
  action_rate_weight: 0.15  # session 15: 3× the recipe's, against its peak speed (1.40× the clips' fastest → 1.08×; docs/learner.md)
  free_arm_weight: 40.0     # session 22: the free-arm limit (its free wrist went 17.0 cm, p95; → 7.2 cm; docs/learner.md)
  aim_sigma_deg: 6.0        # session 37 (session 22: 3°): the aim bonus, as amp_pfnn_8's since session 36
  overspeed_weight: 0.25    # session 33: a quarter of session 22's wrist speed limit (at 1.0 it kept the stroke at 0.68× the clips' fastest),
  start_ramp_s: 0.3         #   no PD-target low-pass, and the start ramp: Fréchet 4.84× → 3.90× GT-NN's, peak accel p95 42 → 10.9 m/s², r_pt 0.594 → 0.595 (3 seeds; docs/learner.md)
  hold_still_phase: true    # session 37 (amp_pfnn_8's since session 36): the phase's clock stops through the clip's hold (session 35: the advancing phase drove the hold's sag; docs/learner.md)
  pace_by_clip: true        # session 37: the gate's and the rest reward's ramps follow the clip's own progress (session 27)
  rest_progress_own: true   # session 37: the way back is measured from the policy's own wrist at the hold's end (session 35)
