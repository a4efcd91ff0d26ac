from sb3_cfql.iql.iql import IQL
from sb3_cfql.iql.policies import CnnPolicy, IQLPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["IQL", "IQLPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
