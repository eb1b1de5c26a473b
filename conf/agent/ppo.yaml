# rsl-rl 5.5.1 OnPolicyRunner config; the paper's Table III where it gives a value.
num_steps_per_env: 24
save_interval: ${save_interval}
check_for_nan: true
logger: tensorboard
obs_groups:
  actor: [policy]
  critic: [critic]
actor:
  class_name: rsl_rl.models.MLPModel
  hidden_dims: [512, 256, 128]
  activation: elu
  obs_normalization: true
  distribution_cfg:
    class_name: badminton_rl.rl.distributions.GaussianDistribution  # rsl-rl's, minus a host sync per sample
    init_std: 1.0
    std_type: scalar
critic:
  class_name: rsl_rl.models.MLPModel
  hidden_dims: [512, 256, 128]
  activation: elu
  obs_normalization: true
algorithm:
  class_name: badminton_rl.rl.ppo.SyncFreePPO  # rsl-rl's PPO, update without host syncs
  cuda_graph: true   # on CUDA, the whole update is captured once and replayed (badminton_rl/rl/ppo.py)
  num_learning_epochs: 5
  # 2, not legged_gym's 4 (Table III gives no mini-batch count): half the optimizer steps per
  # update, twice the batch; with bf16 below, (c)/(b) 0.55 -> 0.61 at 4096 worlds on an H100, the
  # S1 curve within the seed noise on GPU and CPU (BENCHMARKS.md, session 7)
  num_mini_batches: 2
  clip_param: 0.2
  gamma: 0.99
  lam: 0.95
  value_loss_coef: 1.0
  entropy_coef: 0.005
  learning_rate: 1.0e-3
  max_grad_norm: 1.0
  optimizer: adamw
  use_clipped_value_loss: true
  schedule: adaptive
  desired_kl: 0.01
  # rsl-rl's bf16 autocast of the update's forward passes (both PPO classes honour it); on since
  # session 7 (issue 8, BENCHMARKS.md): the update 0.12 -> 0.07 s with num_mini_batches 2
  use_mixed_precision: true
