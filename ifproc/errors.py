"""Errors raised for bad input. Each message names the field, file or line and the offending value."""


class IfprocError(ValueError):
    """Base class: bad configuration or bad input, reported before any state changes."""


class ConfigError(IfprocError):
    """An invalid configuration field (the message starts with the field's dotted name)."""


class InputError(IfprocError):
    """Invalid samples or register updates handed to the emulator."""
