# Ablation "S1 -> S3" (the paper: jumping from S1 to S3 leaves too large a curriculum gap and
# fails): exactly the S3 rewards, with tight swing sigmas from the first iteration and
# randomisation on, but meant to resume from an S1 checkpoint: resume=<s1 run>.
defaults:
  - s3
  - _self_

name: s3_after_s1
previous: s1
