# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (8 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_8
clusters: 8
algorithm:
  amp_cfg:
    discriminator: pfnn
    input_noise: 1.0        # session 9: as amp_pfnn_3 (session 8): the discriminator stays at 0.72-0.87 on policy
                            # pairs and 0.98 of the grid's gestures retract; −0.007 r_pt, faster raise (docs/learner.md)
