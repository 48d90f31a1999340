"""Faults raised inside a tick: by the phase about a plugin, or by a plugin about the rig.

The loop catches both and enters ``fault`` in the same tick, with the exception's message as
the reason (docs/faults.md).
"""

from __future__ import annotations

__all__ = ["PluginFault", "RigFault"]


class PluginFault(Exception):
    """A plugin misbehaved at run time: it raised (anything, ``SystemExit`` included),
    returned what its hook does not allow, or changed what it was only given to read. The
    message names the plugin, its hook, what it did and the state."""


class RigFault(Exception):
    """Raised by a detector or automation that finds the rig not doing what it was told
    (an open-loop motion its measurement does not confirm): the message is the reason."""
