"""One registry of policies by name, used for every output table and figure.

``make("ig-adaptive")`` builds a policy from its name; ``lookahead-<depth>`` takes the depth from
the name, and ``lookahead-<depth>-s<samples>`` (sampled outcomes,
:class:`~activeclass.policies.lookahead.SampledLookahead`; adaptive with a ``-max<samples>``
suffix) the depth and the number of outcome draws. Experiments and extensions add their own with :func:`register`. A bad name or option is
an :class:`~activeclass.InvalidArgument` (it is not a problem description).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

from activeclass.errors import InvalidArgument
from activeclass.policies.base import Policy

__all__ = ["available", "make", "register"]

_FACTORIES: dict[str, Callable[..., Policy]] = {}
_PATTERNS: list[tuple[re.Pattern[str], Callable[[re.Match[str], dict[str, Any]], Policy]]] = []


def register(name: str, factory: Callable[..., Policy], *, overwrite: bool = False) -> None:
    """Register ``factory(**kwargs) -> Policy`` under ``name``."""
    if not overwrite and name in _FACTORIES:
        raise InvalidArgument(f"policy name {name!r} is already registered")
    _FACTORIES[name] = factory


def _register_pattern(
    pattern: str, factory: Callable[[re.Match[str], dict[str, Any]], Policy]
) -> None:
    _PATTERNS.append((re.compile(pattern), factory))


def available() -> list[str]:
    """Registered policy names (patterns shown with a placeholder)."""
    return sorted({*_FACTORIES, "lookahead-<depth>", "lookahead-<depth>-s<samples>"})


def make(policy: str | Policy, **kwargs: Any) -> Policy:
    """A policy from its registry name, or the given instance unchanged.

    >>> make("ig-adaptive").name
    'ig-adaptive'
    >>> make("lookahead-2").depth
    2
    >>> make("lookahead-2-s16-max128", objective="ig").name
    'lookahead-2-s16-max128'
    """
    if isinstance(policy, Policy):
        if kwargs:
            raise InvalidArgument("keyword arguments apply only when a policy is given by name")
        return policy
    if not isinstance(policy, str):
        raise InvalidArgument(f"policy: expected a name or a Policy instance, got {policy!r}")
    if policy in _FACTORIES:
        try:
            return _FACTORIES[policy](**kwargs)
        except TypeError as exc:
            raise InvalidArgument(f"policy {policy!r}: {exc}") from exc
    for pat, factory in _PATTERNS:
        match = pat.fullmatch(policy)
        if match:
            try:
                return factory(match, kwargs)
            except TypeError as exc:
                raise InvalidArgument(f"policy {policy!r}: {exc}") from exc
    raise InvalidArgument(
        f"unknown policy {policy!r}{_did_you_mean(policy)}; available: {', '.join(available())}"
    )


def _did_you_mean(name: str) -> str:
    """``" (did you mean 'ig-adaptive'?)"`` for the closest registered name, or ``""``."""
    import difflib

    candidates = [n for n in available() if "<" not in n] + ["lookahead-2", "lookahead-2-s16"]
    close = difflib.get_close_matches(name, candidates, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _sampled_lookahead(match: re.Match[str], kwargs: dict[str, Any]) -> Policy:
    from activeclass.policies.lookahead import SampledLookahead

    cap = match.group(3)
    return SampledLookahead(
        int(match.group(1)),
        int(match.group(2)),
        max_samples=None if cap is None else int(cap),
        **kwargs,
    )


_register_pattern(r"lookahead-(\d+)-s(\d+)(?:-max(\d+))?", _sampled_lookahead)
