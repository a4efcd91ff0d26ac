from sb3_cfql.rebrac.policies import CnnPolicy, MlpPolicy, MultiInputPolicy, ReBRACPolicy
from sb3_cfql.rebrac.rebrac import ReBRAC

__all__ = ["ReBRAC", "ReBRACPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
