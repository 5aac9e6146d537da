"""The tie tolerance shared by every planner that picks the best of several scores.

It lives at the bottom of the package (it imports nothing) so that both the policies and the
set objectives (:mod:`activeclass.setfunctions`) use the same number without one reaching up
into the other.
"""

from __future__ import annotations

__all__ = ["TIE_TOL"]

#: Scores within this (relative) tolerance of the best count as ties, broken by the lowest view
#: index, so rounding differences between batched and single evaluation never change a choice.
TIE_TOL = 1e-12
