# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (1 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
name: amp_pfnn_1
iterations: 650             # per policy: ~2.7 M samples, ~4 min on 2 cores (docs/learner.md)
clusters: 1
env:
  phase_input: true
algorithm:
  amp_cfg:
    task_reward_weight: 0.7   # ours; the paper's 0.5 / 0.5 trades accuracy for style on our data (docs/learner.md)
    style_reward_weight: 0.3
    discriminator: pfnn
