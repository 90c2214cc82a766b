# AMP base (paper §AMP base): MLP discriminator, phase input to the policy, one policy for all targets.
name: amp_base
iterations: 650             # per policy: ~2.7 M samples, ~4 min on 2 cores (docs/learner.md)
clusters: 1
env:
  phase_input: true
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: mlp
