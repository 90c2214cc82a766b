# AMP-pfnn with a single cluster (paper §AMP-pfnn, K = 1): amp_base with the phase-functioned
# discriminator, one policy for every target.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_1
clusters: 1
iterations: 1400            # one policy for every target: more samples than a cluster's (~5.7 M; session 12)
algorithm:
  amp_cfg:
    discriminator: pfnn
