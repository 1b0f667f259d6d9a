"""PyBullet table-tennis world, simulated camera and arm, and the Gymnasium hitting environments."""

from pingpong_env.registration import register_envs

register_envs()
