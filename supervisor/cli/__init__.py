"""The command line: ``dualtip`` and its commands, the phase stepper."""
