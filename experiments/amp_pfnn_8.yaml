# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (8 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_8
clusters: 8
mirror_clusters: true       # session 16: the 8 clusters are 4 mirror pairs; one policy each, its twin gets it mirrored (docs/learner.md)
iterations: 2000            # session 16: with half the policies, twice the iterations each for the same compute (recipe: 1000)
validation_region_fraction: 1.0  # session 37: validate on 256 targets uniform in each policy's dispatch region, not its clips' boxes (grid r_pt 0.618 → 0.622, Fréchet 1.80× → 1.64× GT-NN's; docs/learner.md)
validation_targets: 256
action_std_final: 0.01      # session 26: the action noise decays from 0.1 to 0.01 over training (docs/learner.md)
algorithm:
  amp_cfg:
    discriminator: pfnn
env:
  free_arm_weight: 40.0     # session 21: r_G −= 40·max(0, d − the clips' farthest)² of the free wrist (docs/learner.md)
  aim_sigma_deg: 6.0        # session 36 (session 21: 3°): + R_PT_MAX·exp(−(θ/6°)²) wherever r_G pays r_pt; σ 3° has no slope past ~6°, where the still hold's misses were (docs/learner.md)
  start_ramp_s: 0.3         # session 26: from a rest start the PD target blends from the start pose over 0.3 s (no first-step kick; docs/learner.md)
  overaccel_weight: 0.001   # session 26: r_G −= 0.001·(wrist acceleration beyond the clips')², m/s² (docs/learner.md)
  rest_settle_sigma_m: 0.1  # session 28: once the clip is back, pay exp(−(d/0.1 m)²); every gesture retracts, rest gap 1.5–2.1 cm (docs/learner.md)
  hold_still_phase: true    # session 36: the phase's clock stops through the clip's hold (session 35: the advancing phase drove the hold's sag; docs/learner.md)
  pace_by_clip: true        # session 36: the gate's and the rest reward's ramps follow the clip's own progress (session 27)
  rest_progress_own: true   # session 36: the way back is measured from the policy's own wrist at the hold's end (session 35)
