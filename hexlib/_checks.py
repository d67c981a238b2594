"""Input validation of the simulator: re-exported from its one home, :mod:`hexlib._validation`."""

from ._validation import check_in_range, check_real_number, param_array

__all__ = ["check_in_range", "param_array", "check_real_number"]
