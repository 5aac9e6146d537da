"""The ``activeclass`` command line (``activeclass --help``).

:mod:`activeclass.cli.app` holds the parser, the core commands (``validate``, ``plan``,
``evaluate``, ``examples``, ``demo``, ``plugins``) and the plug-in table through which the
subpackages add theirs.
"""

from activeclass.cli.app import GROUPS, PLUGINS, build_parser, main, plugin_status

__all__ = ["GROUPS", "PLUGINS", "build_parser", "main", "plugin_status"]
