# AMP base (paper §AMP base): phase input, MLP discriminator, one policy for every target.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_base
clusters: 1
iterations: 1400            # one policy for every target: more samples than a cluster's (~5.7 M; session 12)
algorithm:
  amp_cfg:
    discriminator: mlp
    task_reward_weight: 0.6   # session 15: more style than the recipe's 0.7 / 0.3; with the rate term below, within the motion limits (docs/learner.md)
    style_reward_weight: 0.4
env:
  rest_settle_sigma_m: 0.1  # session 14, the one-policy variants only: once the clip is back, pay exp(−(d/0.1 m)²) (they stopped 12 cm short of rest; on the cluster policies it cost smoothness: docs/learner.md)
  action_rate_weight: 0.15  # session 15: 3× the recipe's, against its rough wrist (accel 2.11× GT-NN's → 1.16×; docs/learner.md)
  overspeed_weight: 1.0     # session 19: r_G −= max(0, v − the clips' fastest)² of the pointing wrist; its seeds raised at 1.5× the clips' fastest (→ 0.9×, r_pt +0.02–0.03; docs/learner.md)
  action_filter: 0.5        # session 19: a ~3.3 Hz low-pass of the PD target against the first step's kick (accel 1.6× GT-NN's → 1.2–1.3×; docs/learner.md)
  aim_sigma_deg: 6.0        # session 37 (session 20: 3°, grid r_pt +0.004 / +0.011 / +0.006 on seeds 0–2): + R_PT_MAX·exp(−(θ/6°)²) wherever r_G pays r_pt; σ 3° has no slope past ~6°, where the still hold's misses were (docs/learner.md)
  start_ramp_s: 0.3         # session 31: the PD target blends from the start pose over 0.3 s: no first-step kick (peak accel p95 39 → 10 m/s²), Fréchet 4.28× → 3.81× GT-NN's, r_pt 0.590 ± 0.008 over 3 seeds (0.591; docs/learner.md)
  hold_still_phase: true    # session 37 (amp_pfnn_8's since session 36): the phase's clock stops through the clip's hold (session 35: the advancing phase drove the hold's sag; docs/learner.md)
  pace_by_clip: true        # session 37: the gate's and the rest reward's ramps follow the clip's own progress (session 27)
  rest_progress_own: true   # session 37: the way back is measured from the policy's own wrist at the hold's end (session 35)
