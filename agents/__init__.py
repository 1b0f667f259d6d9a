"""stable-baselines3 harness: train, evaluate and ablate hitting policies; the ``pingpong`` command."""
