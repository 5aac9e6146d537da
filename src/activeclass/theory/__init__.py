"""Executable theory for active classification (Hollinger, Mitra and Sukhatme 2010, Sections
3-4): exact optimal policies and the adaptivity gap (:mod:`.optimal`), certified bounds beyond the
exact solvers' limits (:mod:`.certified`), the theorem's and other
instances (:mod:`.instances`), exact evaluation of policy trees (:mod:`.tree`), submodularity
checks (:mod:`.submodularity`), the paper-claim studies (:mod:`.checks`) and path-constrained
planning (:mod:`.paths`). The policies ``gbs`` and ``ec2`` live in :mod:`activeclass.policies`.
"""

from __future__ import annotations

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
