from sb3_cfql.ifql.ifql import IFQL
from sb3_cfql.ifql.policies import CnnPolicy, IFQLPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["IFQL", "IFQLPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
