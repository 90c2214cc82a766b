# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (3 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_3
clusters: 3
iterations: 2000            # session 16: as amp_pfnn_8's (recipe: 1000; the shipped K3 partition has no mirror pairs to share)
validation_region_fraction: 1.0  # session 37: as amp_pfnn_8's, validate on 256 targets uniform in each policy's dispatch region (docs/learner.md)
validation_targets: 256
action_std_final: 0.01      # session 30: as amp_pfnn_8's (session 26): the action noise decays from 0.1 to 0.01 over training (docs/learner.md)
algorithm:
  amp_cfg:
    discriminator: pfnn
env:
  free_arm_weight: 40.0     # session 22: as amp_pfnn_8's (session 21): r_G −= 40·max(0, d − the clips' farthest)² of the free wrist (docs/learner.md)
  aim_sigma_deg: 6.0        # session 37 (session 22: 3°): as amp_pfnn_8's since session 36, + R_PT_MAX·exp(−(θ/6°)²) wherever r_G pays r_pt (docs/learner.md)
  start_ramp_s: 0.3         # session 30: as amp_pfnn_8's (session 26): the PD target blends from the start pose over 0.3 s (docs/learner.md)
  overaccel_weight: 0.001   # session 30: as amp_pfnn_8's (session 26): r_G −= 0.001·(wrist acceleration beyond the clips')², m/s² (docs/learner.md)
  rest_settle_sigma_m: 0.1  # session 30: as amp_pfnn_8's (session 28): once the clip is back, pay exp(−(d/0.1 m)²) (docs/learner.md)
  hold_still_phase: true    # session 37 (amp_pfnn_8's since session 36): the phase's clock stops through the clip's hold (docs/learner.md)
  pace_by_clip: true        # session 37: the gate's and the rest reward's ramps follow the clip's own progress (session 27)
  rest_progress_own: true   # session 37: the way back is measured from the policy's own wrist at the hold's end (session 35)
  overspeed_weight: 0.25    # session 38: a quarter of amp_base's wrist speed limit, as amp_pfnn_1's: seed 2 raised at 1.39× the clips' fastest (→ 1.24×, r_pt 0.590 → 0.609; docs/learner.md)
