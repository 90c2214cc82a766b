# AMP base (paper §AMP base): phase input, MLP discriminator, one policy for every target.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_base
clusters: 1
iterations: 1400            # one policy for every target: more samples than a cluster's (~5.7 M; session 12)
action_std_final: 0.01      # session 31: as amp_pfnn_8's (session 26): the action noise decays from 0.1 to 0.01 over training (docs/learner.md)
algorithm:
  amp_cfg:
    discriminator: mlp
    task_reward_weight: 0.6   # session 15: more style than the recipe's 0.7 / 0.3; with the rate term below, within the motion limits (docs/learner.md)
    style_reward_weight: 0.4
env:
  rest_settle_sigma_m: 0.1  # session 14, the one-policy variants only: once the clip is back, pay exp(−(d/0.1 m)²) (they stopped 12 cm short of rest; on the cluster policies it cost smoothness: docs/learner.md)
  action_rate_weight: 0.15  # session 15: 3× the recipe's, against its rough wrist (accel 2.11× GT-NN's → 1.16×; docs/learner.md)
  start_ramp_s: 0.3         # session 31: as amp_pfnn_8's, in place of session 19's speed limit and PD-target low-pass: the PD target
  overaccel_weight: 0.001   #   blends from the start pose over 0.3 s and r_G −= 0.001·(wrist acceleration beyond the clips')²
                            #   (peak acceleration p95 39 → 13 m/s², no first-step kick; docs/learner.md)
  target_region_fraction: 0.25  # session 31: a quarter of the episodes aim at a target drawn from the whole test region, not a clip's box
  aim_sigma_deg: 3.0        # session 20: + R_PT_MAX·exp(−(θ/3°)²) wherever r_G pays r_pt; grid r_pt +0.004 / +0.011 / +0.006 on seeds 0–2 (0.591 ± 0.008), within the motion limits (docs/learner.md)
