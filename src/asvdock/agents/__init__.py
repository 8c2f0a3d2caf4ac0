"""Trained agents as safe files (safetensors + JSON) and every kind of controller as one batched interface."""
