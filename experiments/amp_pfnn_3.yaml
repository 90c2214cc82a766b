# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (3 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
extends: recipes/amp.yaml   # the shipped recipe: action space, rewards, PPO (docs/learner.md)
name: amp_pfnn_3
clusters: 3
algorithm:
  amp_cfg:
    discriminator: pfnn
    input_noise: 1.0        # session 8: instance noise keeps the discriminator at 0.8-0.9 accuracy; smoother,
                            # −0.015 r_pt on validation (docs/learner.md); what the shipped policies were trained with
