from sb3_cfql.value_flows.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, ValueFlowsPolicy
from sb3_cfql.value_flows.value_flows import ValueFlows

__all__ = ["ValueFlows", "ValueFlowsPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
