"""Networks of CFQL / FQL and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy`` aliases.

Four networks, as in the reference (``docs/algorithms.md``, FQL and CFQL), each with its own encoder
(a features extractor; for states SB3's ``FlattenExtractor``, which has no parameters):

- ``critic``: ensemble ``Q_k(s, a)``, k = 1..K, input ``[enc(s), a]``, LayerNorm, plus ``critic_target``
  (a Polyak copy of the critic *and* its encoder);
- ``flow``: the BC flow velocity field ``v(s, x_t, t)``, input ``[enc(s), x_t, t]``;
- ``actor``: the one-step policy ``mu(s, z)``, input ``[enc(s), z]``; it is the policy that acts;
- ``discriminator``: ``D(s, a)``, one logit, input ``[enc(s), a]``, LayerNorm (CFQL only).

The shared pieces (``EncodedNet``, ``CriticEnsemble``, the base ``OfflinePolicy``) live in
:mod:`sb3_cfql.common.policies`.
"""

from __future__ import annotations

from functools import partial
from typing import Any, Dict, List, Optional, Union

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

from sb3_cfql.common.causal import make_discriminator
from sb3_cfql.common.flow import euler_integrate
from sb3_cfql.common.networks import MLP, EnsembleMLP
from sb3_cfql.common.policies import (
    ActingModule,
    CriticEnsemble,
    EncodedNet,
    OfflinePolicy,
    policy_aliases,
)

NET_NAMES = ("critic", "flow", "actor", "discriminator")


class CFQLPolicy(OfflinePolicy):
    """Policy (all networks) of CFQL and FQL.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (Adam over all parameters)
    :param net_arch: hidden widths, either one list for every network or a dict with keys among
        ``critic``, ``flow``, ``actor``, ``discriminator`` (default 4 x 512 for each, as the reference)
    :param n_critics: ensemble size K of the critic
    :param causal: build the discriminator (CFQL); FQL does not need it
    :param critic_layer_norm: LayerNorm in the critic (reference: True)
    :param actor_layer_norm: LayerNorm in the BC flow and one-step actor (reference: False)
    :param discriminator_layer_norm: LayerNorm in the discriminator (reference: True)
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the critic, the BC flow,
        the one-step policy and the discriminator (and the target critic's copy)
    """

    net_names = NET_NAMES
    target_names = ("critic_target",)
    algorithm_name = "CFQL"

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    causal: bool
    critic_layer_norm: bool
    actor_layer_norm: bool
    discriminator_layer_norm: bool

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        n_critics: int = 2,
        causal: bool = True,
        critic_layer_norm: bool = True,
        actor_layer_norm: bool = False,
        discriminator_layer_norm: bool = True,
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics,
            causal=causal,
            critic_layer_norm=critic_layer_norm,
            actor_layer_norm=actor_layer_norm,
            discriminator_layer_norm=discriminator_layer_norm,
        )
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **base_kwargs)
        self._build(self.arch, lr_schedule)

    def _build(self, arch: Dict[str, List[int]], lr_schedule: Schedule) -> None:
        act = self.action_dim
        obs_space = self.observation_space
        scale = self.normalize_images
        enc = self.make_encoder()
        self.critic = CriticEnsemble(
            enc,
            EnsembleMLP(self.n_critics, enc.features_dim + act, arch["critic"], 1, layer_norm=self.critic_layer_norm),
            obs_space,
            scale,
        )
        enc = self.make_encoder()
        self.flow = EncodedNet(
            enc, MLP(enc.features_dim + act + 1, arch["flow"], act, layer_norm=self.actor_layer_norm), obs_space, scale
        )
        enc = self.make_encoder()
        self.actor = EncodedNet(
            enc, MLP(enc.features_dim + act, arch["actor"], act, layer_norm=self.actor_layer_norm), obs_space, scale
        )
        self.discriminator: Optional[EncodedNet] = None
        if self.causal:
            self.discriminator = make_discriminator(self, arch["discriminator"], self.discriminator_layer_norm)
        # The target critic copies the critic with its encoder (a shared encoder is copied too).
        self.critic_target = self.make_target(self.critic)
        self.make_optimizer(lr_schedule)

    # ----------------------------------------------------------------------------------------- acting
    def one_step_actions(self, obs: PyTorchObs, noise: th.Tensor) -> th.Tensor:
        """``clip(mu(s, z), -1, 1)``: the action the policy takes for noise ``z``."""
        return self.actor(obs, noise).clamp(-1.0, 1.0)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        """Stochastic by default (noise ``z ~ N(0, I)``, as the reference evaluates);
        ``deterministic=True`` feeds ``z = 0``, the mode of the noise, giving one fixed action per state
        (not the mode of the action distribution, which a flow policy does not expose)."""
        features = self.actor.encode(observation)
        shape = (features.shape[0], self.action_dim)
        noise = th.zeros(shape, device=features.device) if deterministic else th.randn(shape, device=features.device)
        return self.actor.forward_features(features, noise).clamp(-1.0, 1.0)

    def acting_module(self) -> ActingModule:
        """``(obs, z) -> clip(mu(s, z), -1, 1)``: the one-step policy, the noise as an input (for export)."""
        return ActingModule(self.one_step_actions, {"actor": self.actor}, takes_noise=True, action_dim=self.action_dim)

    # ------------------------------------------------------------------------------------ flow policy
    @th.no_grad()
    def flow_actions_from_features(self, features: th.Tensor, noise: th.Tensor, flow_steps: int) -> th.Tensor:
        """Euler integration of the BC flow from ``x_0 = z`` over ``flow_steps`` steps, then clip."""
        return euler_integrate(partial(self.flow.forward_features, features), noise, flow_steps)

    def flow_actions(self, obs: PyTorchObs, noise: th.Tensor, flow_steps: int = 10) -> th.Tensor:
        """Actions of the BC flow policy (no gradient)."""
        with th.no_grad():
            return self.flow_actions_from_features(self.flow.encode(obs), noise, flow_steps)


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(CFQLPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
