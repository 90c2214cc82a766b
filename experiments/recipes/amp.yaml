# The shipped AMP recipe (docs/learner.md, sessions 6, 7 and 10): every AMP experiment extends this file
# (`extends: recipes/amp.yaml`) and states only what makes it its variant. Not an experiment itself.
iterations: 1000            # per policy: ~4.1 M samples (session 12: the trimmed recipe learns in fewer; docs/learner.md)
validate_every: 50          # keep the iteration whose gestures point, retract and move smoothly best (experiments/validation.py)
env:
  goal_gate: cap_latch     # ours, session 12: over the clip's raise r_G = min(r_pt, ramp·R_PT_MAX), paid in the hold, then latched at the hold's best (docs/learner.md)
  trim_lead_in: true       # session 12: clips (episodes, phase, expert pairs) start 0.1 s before the raise; evaluation shows the stand before it still
  rest_sigma_m: 0.25       # ours: after the hold, reward the wrist back at rest; wide enough to be found from the hold (session 7)
  rest_after_point: true   # ours: that rest reward scaled by how well the hold pointed (docs/learner.md)
  rest_progress: true      # session 13: after the hold, pay the share of the way back to rest (no drop at 3 m/s; docs/learner.md)
  phase_input: true
  action_offset: rest      # ours: a = 0 holds the rest pose; the action spans each joint's reach in the clips (docs/learner.md)
  action_scale: 1.5
  action_rate_weight: 0.05 # ours: −0.05·(‖Δa‖² + ‖Δ²a‖²) in r_G, against chatter at the control rate (docs/learner.md)
  random_start_fraction: 0.5  # half the episodes start at a random clip time (hybrid reference-state init)
  mirror_left: true         # session 10: left-hand episodes shown mirrored, one arm's problem (pointing_task.symmetry)
actor:
  distribution_cfg:          # fixed, small action noise (AMP practice; a learned σ grew into chatter: docs/learner.md)
    class_name: GaussianDistribution
    init_std: 0.1
    learn_std: false
algorithm:
  schedule: fixed            # session 7: with σ fixed at 0.1 the adaptive schedule sat at its 1e-5 floor (KL ∝ Δμ²/σ²)
  learning_rate: 1.0e-4      # session 10: 2× IsaacGymEnvs' 5e-5; with 2 epochs it learns sooner on every task tried (docs/learner.md)
  num_learning_epochs: 2     # session 10: half the PPO passes per sample (was 4): 1.5× the samples per second
  amp_cfg:
    disc_steps: 1             # session 10: one discriminator step per update (was 2)
    input_noise: 1.0          # sessions 8-10: instance noise keeps the discriminator informative (0.7-0.9, not 0.99)
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
