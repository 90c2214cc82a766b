# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (3 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_3
clusters: 3
iterations: 2000            # session 16: as amp_pfnn_8's (recipe: 1000; the shipped K3 partition has no mirror pairs to share)
algorithm:
  amp_cfg:
    discriminator: pfnn
