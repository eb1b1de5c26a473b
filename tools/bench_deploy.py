"""Latency of one full deploy step (EKF update + intercept + observation + policy), one core.

    python tools/bench_deploy.py [--policy policies/target_known/policy.pt] [--steps 2000]

Without a shipped policy it builds a randomly initialised actor of the right shape. The robot
is a fixed reading (the simulator's own step is not part of the robot's 20 ms budget); the
shuttle is a simulated 120 Hz mocap flight restarted whenever it lands. p50 / p99 printed and
written as JSON.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", default="policies/target_known/policy.pt")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--out", default="outputs/bench_deploy.json")
    a = ap.parse_args()
    torch.set_num_threads(1)

    from badminton_rl.deploy.interfaces import RobotReading
    from badminton_rl.deploy.loop import DeployLoop, load_metadata
    from badminton_rl.deploy.sim import MocapConfig, MocapShuttle
    from badminton_rl.mdp import observations as om
    from badminton_rl.sim import robot_spec

    if Path(a.policy).is_file():
        policy = torch.jit.load(a.policy).eval()
        meta = load_metadata(a.policy)
        src = a.policy
    else:
        from rsl_rl.models import MLPModel
        from tensordict import TensorDict

        cfg = om.ObsConfig()
        n_obs = sum(d for _, d in om.actor_layout(cfg))
        actor = MLPModel(TensorDict({"policy": torch.zeros(1, n_obs)}, batch_size=[1]),
                         {"actor": ["policy"]}, "actor", 21, hidden_dims=[512, 256, 128],
                         activation="elu", obs_normalization=True,
                         distribution_cfg={"class_name": "rsl_rl.modules.GaussianDistribution"})
        policy = torch.jit.script(actor.as_jit())
        import dataclasses

        meta = {"obs_config": dataclasses.asdict(cfg), "joint_names": list(robot_spec.JOINT_NAMES),
                "action_scale": 0.25, "home_joint_pos": [0.0] * 21,
                "joint_pos_limits": [[-3.0, 3.0]] * 21, "actor_layout": om.actor_layout(cfg)}
        src = "random actor (no shipped policy)"

    reading = RobotReading(0.0, np.array([0.0, 0, 0.68]), np.array([1.0, 0, 0, 0]),
                           np.zeros(3), np.zeros(3), np.zeros(21), np.zeros(21),
                           np.array([0.3, 0.1, 1.1]), np.array([1.0, 0, 0, 0]))

    class FixedRobot:
        t = 0.0

        def read(self):
            reading.t = self.t
            return reading

        def apply(self, targets):
            self.t += 0.02

    robot = FixedRobot()

    def flight(t0: float) -> MocapShuttle:
        return MocapShuttle([6.5, -0.3, 1.0], [-18.0, -0.5, 13.0], t_launch=t0,
                            cfg=MocapConfig(rate_hz=120))

    loop = DeployLoop(policy, meta, robot=robot, shuttle=flight(0.0))
    ekf_times = []
    for k in range(a.steps):
        if k % 90 == 0:  # a new serve every 1.8 s
            loop.shuttle = flight(robot.t)
            loop.ekf.reset()
        loop.step()
        # EKF part alone: one update + intercept prediction on the current filter
        if loop.ekf.active:
            t0 = time.perf_counter()
            loop.ekf.predict_intercept(robot.t)
            ekf_times.append(time.perf_counter() - t0)
    step = np.array(loop.timings[50:]) * 1e3
    ekf = np.array(ekf_times) * 1e3
    res = {"policy": src, "steps": len(step),
           "deploy_step_ms": {"p50": float(np.percentile(step, 50)),
                              "p99": float(np.percentile(step, 99))},
           "intercept_prediction_ms": {"p50": float(np.percentile(ekf, 50)),
                                       "p99": float(np.percentile(ekf, 99))} if len(ekf) else {},
           "threads": 1, "date": time.strftime("%Y-%m-%d")}
    print(json.dumps(res, indent=2))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
