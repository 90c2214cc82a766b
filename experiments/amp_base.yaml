# AMP base (paper §AMP base): MLP discriminator, phase input to the policy, one policy for all targets.
name: amp_base
clusters: 1
env:
  phase_input: true
algorithm:
  amp_cfg:
    discriminator: mlp
