"""Shared parts of event sources (detectors): jump detection on a measured force."""
