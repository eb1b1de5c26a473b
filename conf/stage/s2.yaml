# S2, precision-guided swing generation: S1 plus the sparse hit reward at each scheduled
# instant (six per episode), swing-style shaping (y_align, hold), energy and collision costs;
# face_the_net and target_approach weights lowered. The swing tolerances start loose and are
# tightened by the curriculum below. Resumes from the S1 checkpoint (resume=<s1 run>).
# A delta over s1: only what changes is written.
defaults:
  - s1
  - _self_

name: s2
previous: s1

# SigmaCurriculum (badminton_rl/rewards/curriculum.py): sigma_p 2.0 -> 0.1 m^2, sigma_r 8.0 ->
# 1.0 rad. mode: error (default: the level follows the measured mean hit errors, one step per
# `patience` iterations at most, so the kernel never goes flat while the racket is still far
# off; error_ratio/num_levels/patience), iteration (start/end count iterations from the start
# of this stage: the paper's "gradually tightened"), or success (threshold/num_levels/patience).
# Why error is the default: TRAINING.md, S2 run 1 (iteration 30 -> 600 tightened too early).
curriculum:
  term: swing
  mode: error
  schedule: geometric
  sigma_p: [2.0, 0.1]
  sigma_r: [8.0, 1.0]
  start: 500
  end: 3000
  threshold: 0.6
  num_levels: 10
  patience: 20
  error_ratio: 0.5

rewards:
  face_the_net: {weight: 5.0}
  target_approach: {weight: 15.0}
  # r_hit (sigma_p/sigma_r here are the loose start; the curriculum owns them during S2)
  swing: {weight: 4000.0, params: {sigma_p: 2.0, sigma_r: 8.0, sigma_v: 3.0}}
  # ours, not the paper's: dense pre-hit shaping (the racket near the target in the last 0.4 s
  # before each instant; TRAINING.md "S2, run 1" for why). S3 drops it with target_approach.
  # lead_speed (m/s) > 0 aims it at p* - n* lead_speed time_to_hit (a straight approach at that
  # speed) instead of at the target itself. Run 2 used lead_speed 0, sigma_r 2.0; run 3 (the
  # shipped policy) these values.
  racket_approach:
    weight: 100.0
    params: {window_before: 0.4, sigma_p: 0.25, sigma_r: 1.0, lead_speed: 2.0}
  # ours, not the paper's: the pelvis placed so that the target sits at `offset` (m, pelvis yaw
  # frame, x forward, y left) in the last window_before s before each instant; the arm cannot
  # present the face to a target ahead of the pelvis (TRAINING.md "S2, run 4"). S2 run 5 trained
  # it at 50 (no effect in 432 iterations), then 150: targets ahead of the pelvis 42 % -> 24 % of
  # the instants (TRAINING.md "S2, run 5"). S3 drops it.
  # window_end (s) > 0 stops it that long before the instant (it then pays while
  # window_end < time_to_hit <= window_before), leaving the backswing to the swing terms.
  hit_stance:
    weight: 150.0
    params: {offset: [-0.15, 0.0], sigma: 0.4, window_before: 0.6, window_end: 0.0}
  y_align: {weight: 5.0, params: {window_before: 0.5, window_after: 0.2}}
  # hold returns -sum_arm (q - q_hold)^2 <= 0, so its weight is positive (as in the paper)
  hold: {weight: 10.0, params: {min_time_to_hit: 1.0, follow_through: 0.3}}
  # r_global
  # ours, not the paper's: a cost per fall (w * dt per event, -200 at -1e4), the env's own fall
  # test. Without it falls after the sixth instant cost almost nothing, and run 5 learned them
  # (TRAINING.md "S2, run 5"). Off (null) in the runs before session 8.
  # The falls are the env's (env.termination's thresholds); the term has no parameters.
  termination: {weight: -10000.0}
  energy: {weight: -0.01}
  collision: {weight: -10.0, params: {threshold: 1.0}}
