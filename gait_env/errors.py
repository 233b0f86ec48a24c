"""The project's two errors of bad input, below every other module (it imports nothing).

:class:`ConfigError`: a setting is unknown, of the wrong type or out of range (a YAML key,
a constructor argument, a spec field); the message names the key and, for a file, the file.
:class:`UsageError`: bad command-line input that argparse itself cannot catch. The CLI ends
either with one line ``gait-env: error: ...`` and exit status 2.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is unknown, of the wrong type or out of range."""


class UsageError(ValueError):
    """Bad command-line input that argparse itself cannot catch."""
