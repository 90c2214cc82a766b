# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (8 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_8
clusters: 8
mirror_clusters: true       # session 16: the 8 clusters are 4 mirror pairs; one policy each, its twin gets it mirrored (docs/learner.md)
iterations: 2000            # session 16: with half the policies, twice the iterations each for the same compute (recipe: 1000)
algorithm:
  amp_cfg:
    discriminator: pfnn
