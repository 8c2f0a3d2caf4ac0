"""Training with Stable-Baselines3: configs (validated without torch), policies, callbacks, checkpoints,
transfer between phases, imitation, the run loop, curricula, CMA-ES evolution and Ray Tune sweeps."""
