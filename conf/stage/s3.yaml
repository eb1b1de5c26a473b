# S3, task-focused refinement: S2 minus the gait-shaping terms and the target approach (they
# interfere with the hitting objective), a stronger torque-limit cost, the swing tolerances
# fixed at S2's last (tight) values, and domain randomisation and observation noise on for sim2real.
# Resumes from the S2 checkpoint (resume=<s2 run>). A delta over s2 (weight: null drops a term).
defaults:
  - s2
  - _self_

name: s3
previous: s2
domain_rand: true
obs_noise: true
curriculum: null
# a resume from S2 keeps the swing sigmas where S2's curriculum left them (its tight end, or
# past it); the params below hold only where the checkpoint has no curriculum (e.g. S1 -> S3)
inherit_sigmas: true

rewards:
  feet_height: {weight: null}
  feet_distance: {weight: null}
  sym_contact_forces: {weight: null}
  sym_step: {weight: null}
  target_approach: {weight: null}
  racket_approach: {weight: null}
  hit_stance: {weight: null}
  dof_torque_limit: {weight: -0.5}
  swing: {params: {sigma_p: 0.1, sigma_r: 1.0}}
  # ours, not the paper's: speed along n* at the instant, paid linearly up to speed_goal (m/s)
  # and in proportion to a tight precision kernel (sigma_p m^2, sigma_r rad), so a fast miss
  # earns nothing. On since session 39 (the shipped policy trained with it: swing 2.95 -> 4.60
  # m/s against plain S3, TRAINING.md "S3, run 4"); stage.rewards.hit_speed.weight=null gives
  # the paper's S3.
  hit_speed: {weight: 4000.0, params: {speed_goal: 5.5, sigma_p: 0.01, sigma_r: 0.5}}
