"""Argument checks of the optimizers: re-exported from their one home, :mod:`hexlib._validation`."""

from .._validation import (  # noqa: F401 - re-exports
    PARAMETER_NAMES,
    auto_progress_allowed,
    check_choice,
    check_generator,
    check_int,
    check_progress,
    check_real,
    per_parameter,
)
