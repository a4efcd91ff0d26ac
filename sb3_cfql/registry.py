"""The one registry of the package's algorithms: ``ALGOS`` maps a lower-case name to its class.

Everything that lists algorithms (the benchmark runner, sweep, report, throughput benchmark and the
rl-zoo3 hook) reads this dict; an algorithm added here appears in all of them, and in the checks of
``common/`` (:mod:`sb3_cfql.common.catalogue`).
"""

from __future__ import annotations

from typing import Dict, Type

from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from sb3_cfql.cfql.cfql import CFQL, FQL
from sb3_cfql.common.catalogue import declare_algorithms
from sb3_cfql.fbrac.fbrac import FBRAC
from sb3_cfql.ifql.ifql import IFQL
from sb3_cfql.iql.iql import IQL
from sb3_cfql.iqn.iqn import IQN
from sb3_cfql.rebrac.rebrac import ReBRAC
from sb3_cfql.value_flows.causal_value_flows import CausalValueFlows
from sb3_cfql.value_flows.value_flows import ValueFlows

#: name -> algorithm class, in the order of the paper's tables (IQL, ReBRAC, FBRAC, IQN, IFQL, FQL, CFQL),
#: then Value Flows and its causal version (the paper's appendix).
ALGOS: Dict[str, Type[OffPolicyAlgorithm]] = {
    "iql": IQL,
    "rebrac": ReBRAC,
    "fbrac": FBRAC,
    "iqn": IQN,
    "ifql": IFQL,
    "fql": FQL,
    "cfql": CFQL,
    "value_flows": ValueFlows,
    "causal_value_flows": CausalValueFlows,
}
declare_algorithms(ALGOS.values())  # for the checks of common/, which cannot import the algorithms


def get_algo(name: str) -> Type[OffPolicyAlgorithm]:
    """The algorithm class registered as ``name`` (case-insensitive).

    :param name: a key of ``ALGOS`` (e.g. "cfql")
    :return: the class
    :raises ValueError: naming the known algorithms when ``name`` is not registered
    """
    key = name.lower()
    if key not in ALGOS:
        raise ValueError(f"unknown algorithm {name!r}; registered: {', '.join(ALGOS)}")
    return ALGOS[key]
