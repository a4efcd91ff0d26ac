"""Networks of FBRAC and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy`` aliases.

As in the reference agent (``docs/algorithms.md``, FBRAC), each network has its own encoder:

- ``critic``: ensemble ``Q_k(s, a)``, k = 1..K (K = 2), input ``[enc(s), a]``, LayerNorm, plus
  ``critic_target`` (a Polyak copy of the critic and its encoder);
- ``flow``: the BC flow velocity field ``v(s, x, t)``, input ``[enc(s), x, t]``, no LayerNorm. The policy is
  the flow itself: ``M`` Euler steps of ``v`` from a noise ``z ~ N(0, I)``, clipped to [-1, 1]. Its one
  encoder is trained by both the flow-matching loss and the actor's Q term (through the Euler steps).
"""

from __future__ import annotations

from functools import partial
from typing import Any, Dict, List, Optional, Union

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

from sb3_cfql.common.flow import euler_integrate
from sb3_cfql.common.networks import MLP, EnsembleMLP
from sb3_cfql.common.policies import ActingModule, CriticEnsemble, EncodedNet, OfflinePolicy, policy_aliases


class FBRACPolicy(OfflinePolicy):
    """Policy (all networks) of FBRAC.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (one Adam over all parameters)
    :param net_arch: hidden widths, one list for every network or a dict with keys among ``critic``, ``flow``
        (default 4 x 512 for each, as the reference)
    :param n_critics: ensemble size K of the critic (reference: 2)
    :param flow_steps: number M of Euler steps of the flow policy (reference: 10)
    :param layer_norm: LayerNorm in the critic (reference: True)
    :param actor_layer_norm: LayerNorm in the velocity field (reference: False)
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the critic and the flow
        actor (and the target critic's copy)
    """

    net_names = ("critic", "flow")
    target_names = ("critic_target",)
    algorithm_name = "FBRAC"

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    flow_steps: int
    layer_norm: bool
    actor_layer_norm: bool

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        n_critics: int = 2,
        flow_steps: int = 10,
        layer_norm: bool = True,
        actor_layer_norm: bool = False,
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics, flow_steps=flow_steps, layer_norm=layer_norm, actor_layer_norm=actor_layer_norm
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
        self.flow = EncodedNet(
            enc, MLP(enc.features_dim + act + 1, arch["flow"], act, layer_norm=actor_layer_norm), obs_space, scale
        )
        self.critic_target = self.make_target(self.critic)
        self.make_optimizer(lr_schedule)

    # ------------------------------------------------------------------------------------ flow policy
    def flow_actions_from_features(self, features: th.Tensor, noise: th.Tensor) -> th.Tensor:
        """``flow(s, z)``: ``M`` Euler steps ``x <- x + v(s, x, i / M) / M`` from ``x_0 = z``, then clip to [-1, 1].

        Differentiable: the actor's Q term backpropagates through every step into the velocity field and
        ``features`` (run it under ``torch.no_grad()`` where no gradient is wanted)."""
        return euler_integrate(partial(self.flow.forward_features, features), noise, self.flow_steps)

    def flow_actions(self, obs: PyTorchObs, noise: th.Tensor) -> th.Tensor:
        """``flow(s, z)`` from observations (with gradients unless called under ``torch.no_grad()``)."""
        return self.flow_actions_from_features(self.flow.encode(obs), noise)

    # ----------------------------------------------------------------------------------------- acting
    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        """One flow sample per state. Stochastic by default (fresh ``z ~ N(0, I)``), which is how the reference
        evaluates (its ``temperature`` argument is ignored by this agent); ``deterministic=True`` integrates from
        ``z = 0``, the mode of the noise, giving one fixed action per state (not the mode of the action
        distribution, which a flow policy does not expose)."""
        features = self.flow.encode(observation)
        shape = (features.shape[0], self.action_dim)
        noise = th.zeros(shape, device=features.device) if deterministic else th.randn(shape, device=features.device)
        return self.flow_actions_from_features(features, noise)

    def acting_module(self) -> ActingModule:
        """``(obs, z) -> flow(s, z)``: the Euler-integrated flow, the noise as an input (for export)."""
        return ActingModule(self.flow_actions, {"flow": self.flow}, takes_noise=True, action_dim=self.action_dim)


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(FBRACPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
