"""The simulator: the biped model, its coordinates, controllers, pushes, feet, batched MJX episodes,
native MuJoCo, linearisation and the analytic LQR design, gait metrics."""
