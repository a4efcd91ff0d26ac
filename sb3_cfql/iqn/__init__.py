from sb3_cfql.iqn.iqn import IQN
from sb3_cfql.iqn.policies import CnnPolicy, IQNPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["IQN", "IQNPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
