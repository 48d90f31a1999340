"""The protocol as a hierarchical state machine: its phase groups, their overrides, the graph."""
