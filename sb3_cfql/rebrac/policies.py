"""Networks of ReBRAC and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy`` aliases.

As in the reference agent (``docs/algorithms.md``, ReBRAC), each network has its own encoder:

- ``critic``: ensemble ``Q_k(s, a)``, k = 1..K (K = 2), input ``[enc(s), a]``, LayerNorm, plus
  ``critic_target``;
- ``actor``: a deterministic policy ``tanh(mu(s))`` (the mode of the reference's tanh-Gaussian; no
  LayerNorm, mean layer initialised small), plus ``actor_target``, its Polyak copy used in the TD target.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Union

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

from sb3_cfql.common.networks import EnsembleMLP, GaussianHead
from sb3_cfql.common.policies import ActingModule, CriticEnsemble, EncodedNet, OfflinePolicy, policy_aliases


class ReBRACPolicy(OfflinePolicy):
    """Policy (all networks) of ReBRAC.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (one Adam over all parameters)
    :param net_arch: hidden widths, one list for every network or a dict with keys among ``critic``, ``actor``
        (default 4 x 512 for each, as the reference)
    :param n_critics: ensemble size K of the critic (reference: 2)
    :param layer_norm: LayerNorm in the critic (reference: True)
    :param actor_layer_norm: LayerNorm in the actor (reference: False)
    :param actor_noise: standard deviation of the exploration noise of a stochastic ``predict`` (reference: 0.2)
    :param actor_noise_clip: its clipping threshold (reference: 0.5)
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the critic and the actor
        (and the targets' copies)
    """

    net_names = ("critic", "actor")
    target_names = ("critic_target", "actor_target")
    algorithm_name = "ReBRAC"

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    layer_norm: bool
    actor_layer_norm: bool
    actor_noise: float
    actor_noise_clip: float

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        n_critics: int = 2,
        layer_norm: bool = True,
        actor_layer_norm: bool = False,
        actor_noise: float = 0.2,
        actor_noise_clip: float = 0.5,
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics,
            layer_norm=layer_norm,
            actor_layer_norm=actor_layer_norm,
            actor_noise=actor_noise,
            actor_noise_clip=actor_noise_clip,
        )
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **base_kwargs)
        act, obs_space, scale, arch = self.action_dim, self.observation_space, self.normalize_images, self.arch
        enc = self.make_encoder()
        self.critic = CriticEnsemble(
            enc,
            EnsembleMLP(n_critics, enc.features_dim + act, arch["critic"], 1, layer_norm=layer_norm),
            obs_space,
            scale,
        )
        enc = self.make_encoder()
        self.actor = EncodedNet(
            enc, GaussianHead(enc.features_dim, arch["actor"], act, layer_norm=actor_layer_norm), obs_space, scale
        )
        self.critic_target = self.make_target(self.critic)
        self.actor_target = self.make_target(self.actor)
        self.make_optimizer(lr_schedule)

    def mode_actions(self, obs: PyTorchObs) -> th.Tensor:
        """``tanh(mu(s))``: the action ReBRAC takes (and the one its actor loss differentiates)."""
        return th.tanh(self.actor(obs))

    def exploration_actions(self, obs: PyTorchObs) -> th.Tensor:
        """``clip(tanh(mu(s)) + clip(N(0, noise^2), +-noise_clip), -1, 1)`` (the reference's temperature 1)."""
        actions = self.mode_actions(obs)
        noise = (th.randn_like(actions) * self.actor_noise).clamp(-self.actor_noise_clip, self.actor_noise_clip)
        return (actions + noise).clamp(-1.0, 1.0)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.mode_actions(observation) if deterministic else self.exploration_actions(observation)

    def acting_module(self) -> ActingModule:
        """``obs -> tanh(mu(s))``, the deterministic action (for export)."""
        return ActingModule(self.mode_actions, {"actor": self.actor}, takes_noise=False, action_dim=self.action_dim)


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(ReBRACPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
