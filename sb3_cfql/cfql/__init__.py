from sb3_cfql.cfql.cfql import CFQL, FQL
from sb3_cfql.cfql.policies import CFQLPolicy, CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CFQL", "FQL", "CFQLPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
