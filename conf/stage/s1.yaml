# S1, footwork acquisition (the paper's 4.2.1.5/4.2.1.6, Table V): walk to six sampled hit
# regions per episode with a natural gait, facing the net. No hit reward yet. Trained from
# scratch. Every term's parameters are written here (the single place they live); later stages
# are deltas over this file: a term they do not mention keeps its weight and parameters.
# Formulas and units: docs/rewards.md; print the resolved table: tools/list_terms.py stage=s1.
name: s1
previous: null  # stage whose checkpoint this one is meant to resume from (resume=); null: scratch
domain_rand: false
obs_noise: false
curriculum: null  # swing sigma schedule (S2 only)

rewards:
  # r_loco
  base_height: {weight: 5.0, params: {offset: 0.0, std: 0.1}}
  base_ang_vel_xy: {weight: -10.0}
  base_orientation: {weight: -50.0}
  contact_no_vel: {weight: -10.0}
  feet_orientation: {weight: 10.0, params: {std: 0.2}}
  feet_no_fly: {weight: -2.0, params: {grace: 0.1}}
  feet_height: {weight: 10.0, params: {target: 0.08, std: 0.03}}
  feet_distance: {weight: 2.0, params: {min_dist: 0.2, max_dist: 0.6, scale: 100.0}}
  air_land_time: {weight: -500.0, params: {max_air_time: 0.5, min_land_time: 0.1}}
  sym_contact_forces: {weight: 1.0, params: {std: 0.5}}
  sym_step: {weight: -5.0}
  face_the_net: {weight: 8.0, params: {yaw: 0.0, std: 0.5}}
  target_approach: {weight: 30.0, params: {scale: 4.0, deadband: 0.3}}
  # r_global
  action_rate: {weight: -0.8}
  dof_pos_limit: {weight: -30.0, params: {soft_ratio: 0.95}}
  dof_vel_limit: {weight: -0.1, params: {soft_ratio: 0.9, clip: 1.0}}
  dof_torque_limit: {weight: -0.1, params: {soft_ratio: 0.9}}
  dof_acc: {weight: -5.0e-5}
  dof_vel: {weight: -1.0e-3}
  dof_torque: {weight: -1.0e-4}
  momentum_positive: {weight: 5.0, params: {v_scale: 0.5, deadband: 0.3}}
