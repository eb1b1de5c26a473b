# S3 with S2's two dense pre-hit terms kept: the paper's S3 drops target_approach (the pelvis
# paid for reaching the next target) and racket_approach (the racket paid for nearing the hit
# point before the instant); this keeps both at S2's weights and parameters. Everything else is
# S3's (randomisation, noise, hit_speed, the tight swing sigmas). S3 run 10's branch H (session
# 47, TRAINING.md "S3, run 10"), there run as stage=s3 with the two weights as overrides.
defaults:
  - s3
  - _self_

name: s3_approach

rewards:
  target_approach: {weight: 15.0}
  racket_approach: {weight: 100.0}
