# Ablation "skip S1" (the paper: skipping S1 diverges): exactly the S2 rewards and sigma
# curriculum, trained from scratch (no resume=).
defaults:
  - s2
  - _self_

name: s2_scratch
previous: null
