# Actor sees the target (position, racket quaternion, time to hit): 87-D + history.
variant: target_known
short_history: 5
long_history: 20
long_stride: 1
shuttle_frames: 6
clip: 100.0
time_to_hit_floor: -0.5  # s: the actor's time_to_hit held here after the last instant (no countdown to the time-out)
noise:                  # Table IV; applied only when the stage sets obs_noise: true
  dof_pos: 0.05
  dof_vel: 0.2
  lin_vel: 0.2
  ang_vel: 0.1
  gravity: 0.1
