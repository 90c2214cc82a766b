# Where amp_pfnn_8's cluster policies start (`init_from: amp_pfnn_init`; session 34, docs/learner.md):
# amp_pfnn_1 without its wrist speed limit, one policy for every target. Not a paper system and not
# evaluated: `pointing main --train` trains it first, into runs/, when a variant starts from it.
extends: amp_pfnn_1.yaml
name: amp_pfnn_init
env:
  overspeed_weight: 0.0     # session 34: started from amp_pfnn_1's speed-limited policy, the cluster policies kept its slow retraction (Fréchet 3.25x GT-NN's over 3 seeds; docs/learner.md)
