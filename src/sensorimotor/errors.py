"""The one exception type for bad input that is not a programming error of the caller.

A caller's mistake in an argument (wrong shape, negative length) raises plain
:class:`ValueError` naming the argument. A problem with something the user handed over
from outside (an unreadable image, a malformed calibration or world file) raises
:class:`InputError`, a subclass of :class:`ValueError`, naming the file. The command line
turns both into one line on stderr and exit code 2.
"""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input from outside the program: a file, an image, a configuration."""
