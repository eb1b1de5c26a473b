# Shuttle EKF (badminton_rl.shuttle.ekf.ShuttleEKF / ekf_batch.ShuttleEKFBatch), group `ekf`.
# Plain YAML; every key is a field of EKFConfig (unknown keys fail at start-up). Units: SI.
# Maths and the choice of each value: docs/ekf.md.

# --- model
length: 3.4                  # nominal aerodynamic length L (m): prior mean of 1/L, or the fixed L
estimate_inv_length: true    # add k = 1/L (1/m) to the state (needed when shuttles differ)
inv_length_std: 0.05         # prior std of k (1/m); k0 = 0.294, alpha in U(0.8,1.2) -> k in [0.245, 0.368]
inv_length_bounds: [0.05, 1.0]  # k is clipped to this range after each update (1/m)

# --- noise
meas_std: 0.002              # mocap position noise std per axis (m)
accel_psd: 0.02              # white-acceleration process noise PSD (m^2/s^3): unmodelled aerodynamics
inv_length_psd: 1.0e-5       # random-walk PSD of k (1/m^2/s)

# --- initialisation and faults
init_samples: 5              # first measurements in the least-squares fit of p0 + v0 t + a t^2/2
init_resid_floor: 0.001      # m, model-error std added to meas_std in that fit (drag jerk)
max_substep: 0.01            # s, longest RK4 substep of the process model
gate_chi2: 16.27             # Mahalanobis gate on the innovation, chi-square 3 dof, p = 0.999
reinit_after_rejects: 5      # this many gate rejections in a row restart the filter (>= init_samples)
reset_gap: 0.5               # s without an accepted measurement: the next one starts a new flight
frame_period: 0.01           # s, nominal mocap period (100 Hz), only for counting dropped frames; null = off

# --- prediction
activation_time: 0.36        # s of flight seen before predict_intercept answers (paper 4.2.2.2)
band: [1.5, 1.6]             # m, interception band; target = first crossing of band[1] while descending
step_scale: 0.3              # intercept search: RK4 step = step_scale / (k |v|)
max_step: 0.08               # s, intercept search: longest step
min_step: 0.001              # s, intercept search: shortest retry step near an apex
max_horizon: 3.0             # s, intercept search: no crossing within this -> "no intercept"
newton_iters: 3              # intercept search: Newton/bisection iterations on the crossing
