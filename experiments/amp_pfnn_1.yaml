# AMP-pfnn with a single cluster (paper §AMP-pfnn, K = 1): amp_base with the phase-functioned
# discriminator, one policy for every target.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_1
clusters: 1
iterations: 1400            # one policy for every target: more samples than a cluster's (~5.7 M; session 12)
action_std_final: 0.01      # session 31: as amp_pfnn_8's and amp_base's: the action noise decays from 0.1 to 0.01 over training (docs/learner.md)
algorithm:
  amp_cfg:
    discriminator: pfnn
env:
  rest_settle_sigma_m: 0.1  # session 14, the one-policy variants only: once the clip is back, pay exp(−(d/0.1 m)²) (they stopped 12 cm short of rest; on the cluster policies it cost smoothness: docs/learner.md)
  action_rate_weight: 0.15  # session 15: 3× the recipe's, against its peak speed (1.40× the clips' fastest → 1.08×; docs/learner.md)
  free_arm_weight: 40.0     # session 22: the free-arm limit (its free wrist went 17.0 cm, p95; → 7.2 cm; docs/learner.md)
  aim_sigma_deg: 3.0        # session 22: the aim bonus, as amp_base's and the cluster variants'
  start_ramp_s: 0.3         # session 31: as amp_pfnn_8's and amp_base's, in place of session 22's speed limit and PD-target
  overaccel_weight: 0.001   #   low-pass: the PD target blends from the start pose over 0.3 s, r_G −= 0.001·(wrist
                            #   acceleration beyond the clips')² (docs/learner.md)
  target_region_fraction: 0.25  # session 31: as amp_base's: a quarter of the episodes aim at a target from the whole test region
