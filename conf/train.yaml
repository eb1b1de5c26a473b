# Training entry point: python -m badminton_rl.train [group=option] [key=value ...]
# Groups: robot, sim, env, obs (target_known | prediction_free), stage (s1 | s2 | s3 | ablations), agent.
defaults:
  - robot: humanoid21
  - sim: default
  - env: badminton
  - obs: target_known
  - stage: s1
  - agent: ppo
  - _self_

num_envs: 4096
device: cuda          # cuda | cuda:N | cpu (Warp's CPU device: a few worlds only)
seed: 1
max_iterations: 1000  # PPO iterations of this run (added to a resumed count)
max_minutes: null     # stop cleanly (checkpoint + exit 0) after this many wall-clock minutes
resume: null          # path of a checkpoint to continue from (weights, optimizer, iteration, curriculum)
resume_reset_optimizer: false  # start a new stage with fresh optimizer state
run_name: ${stage.name}
init_at_random_ep_len: true  # each start (and resumed chunk) spreads the first episodes over 1..6 targets
save_interval: 50     # iterations between checkpoints (plus one at the end)
tf32: true            # TF32 matmuls on NVIDIA GPUs (float32 MLPs, PPO update; physics and the float64 EKF
                      # untouched): learn 0.14 -> 0.10 s per iteration on an H100 (BENCHMARKS.md); ~1e-3
                      # relative matmul error; false for exact float32

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${run_name}
  job:
    chdir: false
