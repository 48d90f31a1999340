"""Recording a run to HDF5, reading it back, and drawing the standard figures."""
