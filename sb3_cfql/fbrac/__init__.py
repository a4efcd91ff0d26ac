from sb3_cfql.fbrac.fbrac import FBRAC
from sb3_cfql.fbrac.policies import CnnPolicy, FBRACPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["FBRAC", "FBRACPolicy", "MlpPolicy", "CnnPolicy", "MultiInputPolicy"]
