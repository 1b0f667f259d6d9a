"""PyBullet table-tennis world, simulated camera and arm, and the Gymnasium hitting environments."""
