# Batched MuJoCo-Warp simulator (badminton_rl/sim/simulator.py). nworld/device come from the
# top-level num_envs/device.
dt: 0.002           # s: PD loop at 500 Hz
decimation: 10      # policy at 50 Hz
nconmax: 32         # contacts per world (sized from measurements, see robots/humanoid21/README.md)
njmax: 128          # constraint rows per world
cuda_graph: true
refresh: true
iterations: null
ls_iterations: null
keyframe: home
randomize_fields: []
