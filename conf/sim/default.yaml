# Batched MuJoCo-Warp simulator (badminton_rl/sim/simulator.py). nworld/device come from the
# top-level num_envs/device.
dt: 0.002           # s: PD loop at 500 Hz
decimation: 10      # policy at 50 Hz
nconmax: 48         # contacts per world (max seen in falls: 17, robots/humanoid21/README.md)
njmax: 200          # constraint rows per world
cuda_graph: true
refresh: true
iterations: null
ls_iterations: null
run_qacc_smooth: true  # false: MuJoCo-Warp skips qacc_smooth and M's factorisation (experimental)
keyframe: home
randomize_fields: []
