# AMP base (paper §AMP base): phase input, MLP discriminator, one policy for every target.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_base
clusters: 1
iterations: 2000            # one policy for every target: more samples than a cluster's (~8.2 M, session 10)
algorithm:
  amp_cfg:
    discriminator: mlp
