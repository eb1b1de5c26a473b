# The badminton task (badminton_rl/envs/badminton.py).
action_scale: 0.25
clip_actions: 100.0
check_actions: true
compile: false            # torch.compile reward terms and hit metrics (fewer kernels on a GPU)
cuda_graph: true          # on a GPU: the env step's torch work replayed as CUDA graphs
log_interval: 24          # set to agent.num_steps_per_env by the trainer
schedule:
  num_targets: 6
  recovery_s: [1.0, 2.0]   # s after the last instant, drawn per episode (a number: fixed)
  start_delay_s: [0.0, 0.5]
  fast_move_share: 0.0     # share of targets 2-6 drawn as fast moves (0: the dataset's own mix)
  fast_move_speed: 0.75    # m/s the move to such a target asks at least (distance / lead time)
  fast_move_candidates: 8  # uniform draws it picks the first fast one from (else the fastest)
termination:
  min_base_height: 0.40
  max_tilt: 1.0
init:
  pos_x: [-0.6, 0.0]
  pos_y: [-0.2, 0.4]
  yaw: [-0.3, 0.3]
  joint_noise: 0.05
dataset:
  path: data/targets_seed0.pt
  n_raw: 2000000
  seed: 0
  alpha_range: null
domain_rand:              # Table IV; applied only when the stage sets domain_rand: true
  friction: true
  friction_range: [0.5, 1.0]
  push: true
  push_interval_s: 5.0
  max_push_vel_xy: 0.5
  max_push_ang_vel: 0.5
  base_com: true
  base_com_range: [-0.08, 0.08]
  joint_friction: true
  joint_friction_range: [0.01, 1.0]
  added_inertia: true
  added_inertia_range: [0.01, 0.1]
  inertia_body: torso
