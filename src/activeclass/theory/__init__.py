"""Executable theory for active classification (Hollinger, Mitra and Sukhatme 2010, Sections
3-4): exact optimal policies and the adaptivity gap (:mod:`.optimal`), certified bounds beyond the
exact solvers' limits (:mod:`.certified`), the theorem's and other
instances (:mod:`.instances`), exact evaluation of policy trees (:mod:`.tree`), submodularity
checks (:mod:`.submodularity`), the paper-claim studies (:mod:`.checks`) and path-constrained
planning (:mod:`.paths`). The policies ``gbs`` and ``ec2`` live in :mod:`activeclass.policies`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from activeclass._lazy import lazy_names

if TYPE_CHECKING:  # what the names are, for type checkers; loaded on first use below
    from activeclass.theory.certified import BoundsResult, bounds
    from activeclass.theory.instances import (
        all_subsets_instance,
        binary_search_instance,
        class_pose_instance,
        is_noiseless,
        random_noiseless_instance,
        random_noisy_instance,
        random_ordered_instance,
    )
    from activeclass.theory.optimal import (
        AdaptivityGap,
        OptimalResult,
        adaptivity_gap,
        optimal_ordering,
        optimal_policy,
    )
    from activeclass.theory.paths import (
        PathResult,
        exhaustive_path,
        greedy_ratio_path,
        metric_closure,
        recursive_greedy,
    )
    from activeclass.theory.submodularity import (
        SubmodularityReport,
        Violation,
        check_adaptive,
        check_set_function,
    )
    from activeclass.theory.tree import (
        ExactEvaluation,
        FixedSequencePolicy,
        OptimalTreePolicy,
        PolicyNode,
        evaluate_exactly,
    )

__all__ = [
    "AdaptivityGap",
    "BoundsResult",
    "ExactEvaluation",
    "FixedSequencePolicy",
    "OptimalResult",
    "OptimalTreePolicy",
    "PathResult",
    "PolicyNode",
    "SubmodularityReport",
    "Violation",
    "adaptivity_gap",
    "all_subsets_instance",
    "binary_search_instance",
    "bounds",
    "check_adaptive",
    "check_set_function",
    "class_pose_instance",
    "evaluate_exactly",
    "exhaustive_path",
    "greedy_ratio_path",
    "is_noiseless",
    "metric_closure",
    "optimal_ordering",
    "optimal_policy",
    "random_noiseless_instance",
    "random_noisy_instance",
    "random_ordered_instance",
    "recursive_greedy",
]

# Public name -> the module that defines it (nothing heavy loads before a name is used).
_LAZY: dict[str, str] = {
    "BoundsResult": "activeclass.theory.certified",
    "bounds": "activeclass.theory.certified",
    "all_subsets_instance": "activeclass.theory.instances",
    "binary_search_instance": "activeclass.theory.instances",
    "class_pose_instance": "activeclass.theory.instances",
    "is_noiseless": "activeclass.theory.instances",
    "random_noiseless_instance": "activeclass.theory.instances",
    "random_noisy_instance": "activeclass.theory.instances",
    "random_ordered_instance": "activeclass.theory.instances",
    "AdaptivityGap": "activeclass.theory.optimal",
    "OptimalResult": "activeclass.theory.optimal",
    "adaptivity_gap": "activeclass.theory.optimal",
    "optimal_ordering": "activeclass.theory.optimal",
    "optimal_policy": "activeclass.theory.optimal",
    "PathResult": "activeclass.theory.paths",
    "exhaustive_path": "activeclass.theory.paths",
    "greedy_ratio_path": "activeclass.theory.paths",
    "metric_closure": "activeclass.theory.paths",
    "recursive_greedy": "activeclass.theory.paths",
    "SubmodularityReport": "activeclass.theory.submodularity",
    "Violation": "activeclass.theory.submodularity",
    "check_adaptive": "activeclass.theory.submodularity",
    "check_set_function": "activeclass.theory.submodularity",
    "ExactEvaluation": "activeclass.theory.tree",
    "FixedSequencePolicy": "activeclass.theory.tree",
    "OptimalTreePolicy": "activeclass.theory.tree",
    "PolicyNode": "activeclass.theory.tree",
    "evaluate_exactly": "activeclass.theory.tree",
}

__getattr__, __dir__ = lazy_names(__name__, _LAZY)
