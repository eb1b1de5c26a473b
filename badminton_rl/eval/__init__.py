"""Evaluation and experiments: hit statistics of a policy on held-out targets."""
