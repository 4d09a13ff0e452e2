"""The package version, in a leaf module: the results files record it, and their writers sit below
``pomdpkit/__init__``."""

__version__ = "0.1.0"
