"""Deployment: the 50 Hz loop (EKF + observation + TorchScript policy), robot/shuttle interfaces,
and simulator-backed implementations for replay and tests."""
