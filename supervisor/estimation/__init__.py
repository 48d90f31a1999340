"""What the supervisor estimates from measurements: guide fits, hysteresis, the scene layout."""
