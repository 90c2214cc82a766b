# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (3 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_3
clusters: 3
iterations: 2000            # session 16: as amp_pfnn_8's (recipe: 1000; the shipped K3 partition has no mirror pairs to share)
action_std_final: 0.01      # session 30: as amp_pfnn_8's (session 26): the action noise decays from 0.1 to 0.01 over training (docs/learner.md)
algorithm:
  amp_cfg:
    discriminator: pfnn
env:
  free_arm_weight: 40.0     # session 22: as amp_pfnn_8's (session 21): r_G −= 40·max(0, d − the clips' farthest)² of the free wrist (docs/learner.md)
  aim_sigma_deg: 3.0        # session 22: + R_PT_MAX·exp(−(θ/3°)²) wherever r_G pays r_pt (docs/learner.md)
  start_ramp_s: 0.3         # session 30: as amp_pfnn_8's (session 26): the PD target blends from the start pose over 0.3 s (docs/learner.md)
  overaccel_weight: 0.001   # session 30: as amp_pfnn_8's (session 26): r_G −= 0.001·(wrist acceleration beyond the clips')², m/s² (docs/learner.md)
  rest_settle_sigma_m: 0.1  # session 30: as amp_pfnn_8's (session 28): once the clip is back, pay exp(−(d/0.1 m)²) (docs/learner.md)
