"""sb3_cfql: Causal Flow Q-Learning (CFQL), Flow Q-Learning (FQL) and the paper's baselines for Stable-Baselines3.

The algorithms (each with its policies in ``sb3_cfql.<algo>.policies``, chosen by name as in SB3:
``CFQL("MlpPolicy", env)``), the registry of them by name, and the environment and evaluation helpers.
"""

from sb3_cfql.cfql.cfql import CFQL, FQL
from sb3_cfql.common.compilation import NonFiniteLossError
from sb3_cfql.common.env_util import make_env, make_vec_env
from sb3_cfql.common.evaluation import evaluate
from sb3_cfql.fbrac.fbrac import FBRAC
from sb3_cfql.ifql.ifql import IFQL
from sb3_cfql.iql.iql import IQL
from sb3_cfql.iqn.iqn import IQN
from sb3_cfql.rebrac.rebrac import ReBRAC
from sb3_cfql.registry import ALGOS, get_algo
from sb3_cfql.value_flows.causal_value_flows import CausalValueFlows
from sb3_cfql.value_flows.value_flows import ValueFlows
from sb3_cfql.version import __version__

__all__ = [
    "CFQL",
    "FQL",
    "IQL",
    "ReBRAC",
    "FBRAC",
    "IQN",
    "IFQL",
    "ValueFlows",
    "CausalValueFlows",
    "ALGOS",
    "get_algo",
    "make_env",
    "make_vec_env",
    "evaluate",
    "NonFiniteLossError",
    "__version__",
]
