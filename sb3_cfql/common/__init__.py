"""The common layer: what every algorithm shares, above ``sb3_cfql.data`` and below the algorithms.

The offline base (loop, update step, data set-up, saving), online fine-tuning, the policy and network
building blocks, evaluation environments, export, saved-file checks and argument checks. It imports no
algorithm (:mod:`sb3_cfql.common.catalogue` is how its checks learn of them). The names below are the
layer's public API, each imported from its module on first use. See ``docs/architecture.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sb3_cfql.data.lazy import lazy_exports

if TYPE_CHECKING:
    from sb3_cfql.common.causal import CausalObjective, make_discriminator
    from sb3_cfql.common.compilation import NonFiniteLossError, UpdateRunner
    from sb3_cfql.common.env_util import IsSuccessWrapper, make_env, make_ogbench_env, make_vec_env
    from sb3_cfql.common.evaluation import evaluate
    from sb3_cfql.common.expectile import ExpectileValueAlgorithm
    from sb3_cfql.common.export import ExportError, export_policy, load_exported
    from sb3_cfql.common.offline_algorithm import ConfounderFitError, OfflineAlgorithm
    from sb3_cfql.common.online import OnlineMixin
    from sb3_cfql.common.policies import (
        CriticEnsemble,
        EncodedNet,
        NonFiniteObservationError,
        OfflinePolicy,
        ValueNet,
        policy_aliases,
    )
    from sb3_cfql.common.save_util import SavedFileError
    from sb3_cfql.common.torch_layers import ImpalaCombinedExtractor, ImpalaEncoder
    from sb3_cfql.common.validation import HyperparameterError
    from sb3_cfql.common.video import VideoEvalCallback, record_video

#: exported name -> the module that defines it (imported on first use)
_EXPORTS = {
    "OfflineAlgorithm": "sb3_cfql.common.offline_algorithm",
    "ConfounderFitError": "sb3_cfql.common.offline_algorithm",
    "OnlineMixin": "sb3_cfql.common.online",
    "ExpectileValueAlgorithm": "sb3_cfql.common.expectile",
    "OfflinePolicy": "sb3_cfql.common.policies",
    "CriticEnsemble": "sb3_cfql.common.policies",
    "ValueNet": "sb3_cfql.common.policies",
    "EncodedNet": "sb3_cfql.common.policies",
    "NonFiniteObservationError": "sb3_cfql.common.policies",
    "policy_aliases": "sb3_cfql.common.policies",
    "CausalObjective": "sb3_cfql.common.causal",
    "make_discriminator": "sb3_cfql.common.causal",
    "ImpalaEncoder": "sb3_cfql.common.torch_layers",
    "ImpalaCombinedExtractor": "sb3_cfql.common.torch_layers",
    "UpdateRunner": "sb3_cfql.common.compilation",
    "NonFiniteLossError": "sb3_cfql.common.compilation",
    "make_env": "sb3_cfql.common.env_util",
    "make_vec_env": "sb3_cfql.common.env_util",
    "make_ogbench_env": "sb3_cfql.common.env_util",
    "IsSuccessWrapper": "sb3_cfql.common.env_util",
    "evaluate": "sb3_cfql.common.evaluation",
    "export_policy": "sb3_cfql.common.export",
    "load_exported": "sb3_cfql.common.export",
    "ExportError": "sb3_cfql.common.export",
    "record_video": "sb3_cfql.common.video",
    "VideoEvalCallback": "sb3_cfql.common.video",
    "SavedFileError": "sb3_cfql.common.save_util",
    "HyperparameterError": "sb3_cfql.common.validation",
}

__all__ = [
    "OfflineAlgorithm",
    "ConfounderFitError",
    "OnlineMixin",
    "ExpectileValueAlgorithm",
    "OfflinePolicy",
    "CriticEnsemble",
    "ValueNet",
    "EncodedNet",
    "NonFiniteObservationError",
    "policy_aliases",
    "CausalObjective",
    "make_discriminator",
    "ImpalaEncoder",
    "ImpalaCombinedExtractor",
    "UpdateRunner",
    "NonFiniteLossError",
    "make_env",
    "make_vec_env",
    "make_ogbench_env",
    "IsSuccessWrapper",
    "evaluate",
    "export_policy",
    "load_exported",
    "ExportError",
    "record_video",
    "VideoEvalCallback",
    "SavedFileError",
    "HyperparameterError",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
