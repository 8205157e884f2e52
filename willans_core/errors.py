"""Error types of the core.

Each is a small subclass of a built-in type, so callers may catch either. Every
message names the bad value and what is allowed; the UI shows it as it is.
"""

from __future__ import annotations


class CycleDataError(ValueError):
    """A drive cycle (built-in or uploaded) is malformed or implausible."""


class ParameterError(ValueError):
    """A model parameter or vehicle input is outside its allowed range."""


class UnknownIdError(ValueError):
    """A vehicle or cycle id is not one of the known ids."""


class AssetError(RuntimeError):
    """A shipped asset file is missing or corrupt."""


class FitError(RuntimeError):
    """A fit cannot be carried out with the given data and locks."""
