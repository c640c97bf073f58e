"""Errors that the command line turns into one line and an exit status.

``UsageError`` (exit status 2) means the user asked for something that cannot be: a bad recipe, an
unknown name, a missing file. ``ZooError`` (exit status 1) means something failed while running.
Both carry a message that says what to change; ``zoo --debug`` shows the traceback.
"""

from __future__ import annotations


class ZooError(Exception):
    """A failure while running; the command line exits with status 1."""

    exit_code = 1


class UsageError(ZooError):
    """Bad input from the user (recipe, name, file); the command line exits with status 2."""

    exit_code = 2


class RecipeError(UsageError):
    """A recipe that cannot be read, composed or built."""


class RegistryError(UsageError):
    """An unknown, duplicate or unimportable component name."""


class PluginAPIError(RegistryError):
    """A plugin uses a base class of zoo the way an earlier version of the plugin API did
    (:mod:`zoo.plugin_api`): the message names the change and the section of docs/PLUGINS.md."""
