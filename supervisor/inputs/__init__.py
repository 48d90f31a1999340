"""What the researcher writes: the rig configuration, the protocol, units, YAML lines,
validation."""
