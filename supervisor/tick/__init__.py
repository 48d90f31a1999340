"""One tick of the loop: measurement, sensing, the active phase, safety, the hold."""
