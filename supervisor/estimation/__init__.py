"""What the supervisor estimates from measurements: guide fits, hysteresis, the scene estimate
(where each sphere is, how well it is known, from what), the geometry of targets."""
