"""Seeded, batched evaluation: episode metrics, rollouts, start files and the thesis's test starts, and
the progress of a run's kept agents."""
