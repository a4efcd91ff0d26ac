"""sb3_cfql: Causal Flow Q-Learning (CFQL), Flow Q-Learning (FQL) and the paper's baselines for Stable-Baselines3."""

from sb3_cfql.cfql.cfql import CFQL, FQL, NonFiniteLossError
from sb3_cfql.cfql.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_cfql.common.env_util import make_env, make_vec_env
from sb3_cfql.common.evaluation import evaluate
from sb3_cfql.fbrac.fbrac import FBRAC
from sb3_cfql.ifql.ifql import IFQL
from sb3_cfql.iql.iql import IQL
from sb3_cfql.iqn.iqn import IQN
from sb3_cfql.rebrac.rebrac import ReBRAC
from sb3_cfql.value_flows.causal_value_flows import CausalValueFlows
from sb3_cfql.value_flows.value_flows import ValueFlows
from sb3_cfql.registry import ALGOS, get_algo

__version__ = "0.1.0"

__all__ = ["CFQL", "FQL", "IQL", "ReBRAC", "FBRAC", "IQN", "IFQL", "ValueFlows", "CausalValueFlows", "NonFiniteLossError", "MlpPolicy", "CnnPolicy", "MultiInputPolicy", "make_env", "make_vec_env", "evaluate", "ALGOS", "get_algo", "__version__"]
