# s3_approach with S2's swing curriculum kept on, for a switch to S3 before S2's curriculum has
# reached its tight end (the 2 h line, TRAINING.md "The 2 h line"). Without a curriculum, S3 holds
# the swing sigmas where the resumed S2 checkpoint left them (inherit_sigmas): near S2's tight end
# on the shipped line (level 15 of 18), but frozen loose after an early switch. Here a resume from
# S2 (or from this stage) continues the curriculum's level, a resume from a plain S3 checkpoint
# starts it at the level nearest the sigmas that checkpoint held, and the error mode tightens it as
# the measured hit errors fall. The schedule is S2 runs 4-5's: S2's 10-level schedule extended to 18
# levels with the same per-level steps (sigma_p 2.0 * 0.05 ** 1.8 m^2 at the tight end).
defaults:
  - s3_approach
  - _self_

name: s3_approach_tightening

curriculum:
  term: swing
  mode: error
  schedule: geometric
  sigma_p: [2.0, 0.009103]
  sigma_r: [8.0, 0.18946]
  start: 500
  end: 3000
  threshold: 0.6
  num_levels: 18
  patience: 20
  error_ratio: 0.5
