"""Conformance checks for rig adapters: ``run_checks`` (what ``dualtip check`` prints) and
``RigConformance``, the same checks as pytest tests for a lab's own adapter."""

from __future__ import annotations

from dualtip.supervisor.testing.checks import CHECKS, Bench, Outcome, run_checks
from dualtip.supervisor.testing.suite import RigConformance

__all__ = ["CHECKS", "Bench", "Outcome", "RigConformance", "run_checks"]
