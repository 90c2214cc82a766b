# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (8 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_8
clusters: 8
algorithm:
  amp_cfg:
    discriminator: pfnn
