"""The one error type for bad input (configs, data files, CLI arguments, sensor values).

The CLI turns it into a single line on stderr and exit code 2, so every message names the
field, the value it got and what is allowed.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input: `field` got `value`; `allowed` says what would be accepted."""

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}: got {value!r}; allowed: {allowed}")
