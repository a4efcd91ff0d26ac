"""Networks of IQL and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy`` aliases.

As in the reference agent (``docs/algorithms.md``, IQL), each network has its own encoder:

- ``value``: ``V(s)``, input ``enc(s)``, LayerNorm;
- ``critic``: ensemble ``Q_k(s, a)``, k = 1..K (K = 2), input ``[enc(s), a]``, LayerNorm, plus
  ``critic_target`` (a Polyak copy of the critic and its encoder);
- ``actor``: a Gaussian policy, mean ``mu(s)`` (no LayerNorm, no tanh, mean layer initialised small) and a
  fixed standard deviation 1. It acts with its mean (the reference evaluates at temperature 0).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Union, cast

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

from sb3_cfql.common.networks import MLP, EnsembleMLP, GaussianHead
from sb3_cfql.common.policies import ActingModule, CriticEnsemble, EncodedNet, OfflinePolicy, ValueNet, policy_aliases


class GaussianActorPolicy(OfflinePolicy):
    """Shared acting code of the policies whose actor is a :class:`~sb3_cfql.common.networks.GaussianHead`
    (``self.actor``): ``mean_actions`` is the action of ``deterministic=True``; a stochastic ``predict``
    adds the exploration noise of :meth:`exploration_actions`."""

    actor: EncodedNet

    def mean_actions(self, obs: PyTorchObs) -> th.Tensor:
        """The actor's deterministic action in [-1, 1]."""
        return self.actor(obs).clamp(-1.0, 1.0)

    def exploration_actions(self, obs: PyTorchObs) -> th.Tensor:
        """A sample ``N(mu(s), std^2)``, clipped to [-1, 1] (online exploration)."""
        mean = self.actor(obs)
        std = th.exp(cast(GaussianHead, self.actor.head).log_std_like(mean))
        return (mean + std * th.randn_like(mean)).clamp(-1.0, 1.0)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.mean_actions(observation) if deterministic else self.exploration_actions(observation)

    def acting_module(self) -> ActingModule:
        """``obs -> clip(mu(s), -1, 1)``, the deterministic action (for export)."""
        return ActingModule(self.mean_actions, {"actor": self.actor}, takes_noise=False, action_dim=self.action_dim)


class IQLPolicy(GaussianActorPolicy):
    """Policy (all networks) of IQL.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (one Adam over all parameters)
    :param net_arch: hidden widths, one list for every network or a dict with keys among ``value``,
        ``critic``, ``actor`` (default 4 x 512 for each, as the reference)
    :param n_critics: ensemble size K of the critic (reference: 2)
    :param layer_norm: LayerNorm in the value and critic networks (reference: True)
    :param actor_layer_norm: LayerNorm in the actor (reference: False)
    :param const_std: the actor's standard deviation is fixed to 1 (reference: True); else a learned vector
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the value, the critic and
        the actor (and the target critic's copy)
    """

    net_names = ("value", "critic", "actor")
    target_names = ("critic_target",)
    algorithm_name = "IQL"

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    layer_norm: bool
    actor_layer_norm: bool
    const_std: bool

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        n_critics: int = 2,
        layer_norm: bool = True,
        actor_layer_norm: bool = False,
        const_std: bool = True,
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics, layer_norm=layer_norm, actor_layer_norm=actor_layer_norm, const_std=const_std
        )
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **base_kwargs)
        act, obs_space, scale, arch = self.action_dim, self.observation_space, self.normalize_images, self.arch
        enc = self.make_encoder()
        self.value = ValueNet(enc, MLP(enc.features_dim, arch["value"], 1, layer_norm=layer_norm), obs_space, scale)
        enc = self.make_encoder()
        self.critic = CriticEnsemble(
            enc,
            EnsembleMLP(n_critics, enc.features_dim + act, arch["critic"], 1, layer_norm=layer_norm),
            obs_space,
            scale,
        )
        enc = self.make_encoder()
        self.actor = EncodedNet(
            enc,
            GaussianHead(enc.features_dim, arch["actor"], act, layer_norm=actor_layer_norm, const_std=const_std),
            obs_space,
            scale,
        )
        self.critic_target = self.make_target(self.critic)
        self.make_optimizer(lr_schedule)


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(IQLPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
