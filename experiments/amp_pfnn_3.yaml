# AMP-pfnn (paper §AMP-pfnn): phase-functioned discriminator, phase input, one policy per target
# cluster (3 cluster(s) of the MeanShift partition); at test time the nearest training target's cluster.
name: amp_pfnn_3
clusters: 3
env:
  phase_input: true
algorithm:
  amp_cfg:
    discriminator: pfnn
