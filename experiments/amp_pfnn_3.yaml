# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (3 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_3
clusters: 3
algorithm:
  amp_cfg:
    discriminator: pfnn
