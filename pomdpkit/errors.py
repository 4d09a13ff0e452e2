"""The error a problem raises when it lacks a method; a leaf module, so that the updaters (which the problem's
``default_updater`` builds) can raise it without importing the problem contract back."""

from __future__ import annotations


class MissingMethodError(NotImplementedError):
    """A problem lacks a method that the caller needs; the message names the method and the fix."""
