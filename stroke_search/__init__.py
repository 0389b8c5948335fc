"""Offline stroke search: Pinocchio IK candidates, noisy batched MuJoCo rollouts, a robust cost, Optuna."""
