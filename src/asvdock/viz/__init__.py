"""Figures and animations of episodes, evaluations and training runs."""
