"""Co-simulation orchestration: scenarios, runners, master algorithms, analysis and the CLI.

The physics packages (:mod:`kite_unit`, :mod:`platform_unit`) never import this package.
"""

__version__ = "0.1.0"
