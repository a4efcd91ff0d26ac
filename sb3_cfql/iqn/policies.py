"""Networks of IQN and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy`` aliases.

Two networks, as in the reference agent (``docs/algorithms.md``, IQN), each with its own encoder:

- ``critic``: the implicit quantile critic ``Z_k(s, a, tau)``, k = 1..K (K = 2): ``e_sa = W_1 [enc(s), a]`` and
  ``e_tau = W_2 cos(pi i tau)_{i=1..64}`` (both linear, 512 wide, shared by the members), then K MLPs
  (LayerNorm) on ``e_sa * e_tau`` give one quantile per ``tau``; plus ``critic_target`` (a Polyak copy of
  the critic *and* its encoder);
- ``flow``: the BC flow velocity field ``v(s, x, t)``, input ``[enc(s), x, t]`` (LayerNorm, the reference's
  ``actor_layer_norm=True``).

It acts with the rejection-sampling policy ``pi_RS``: ``num_samples`` flow actions per state, each scored by
the mean over ``num_quantiles`` taus of the members' aggregated quantiles (online critic), the best kept.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any, Dict, List, Optional, Tuple, Union

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_cfql.common.flow import euler_integrate
from sb3_cfql.common.networks import MLP, EnsembleMLP
from sb3_cfql.common.policies import ActingModule, EncodedNet, OfflinePolicy, policy_aliases

#: Seed of the fixed candidate noises of ``predict(deterministic=True)``.
DETERMINISTIC_NOISE_SEED = 0


def _xavier_linear(in_dim: int, out_dim: int) -> nn.Linear:
    """A linear layer with the reference's initialisation (Xavier uniform weights, zero bias)."""
    layer = nn.Linear(in_dim, out_dim)
    nn.init.xavier_uniform_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer


class ImplicitQuantileHead(nn.Module):
    """``Z_k(x, tau)`` for all k at once, on inputs ``x = [enc(s), a]`` (the reference's ``ImplicitQuantileValue``).

    ``e_x = W_1 x`` and ``e_tau = W_2 phi(tau)`` with ``phi(tau)_i = cos(pi i tau)``, i = 1..num_cosines, are
    linear (no activation, no LayerNorm: the reference's one-layer MLPs) and shared by the members; the K
    member MLPs take ``e_x * e_tau`` and return one quantile per tau.

    :param n_members: ensemble size K
    :param in_dim: width of ``x``
    :param hidden_dims: hidden widths of each member MLP
    :param embedding_dim: width of ``e_x`` and ``e_tau`` (reference: 512)
    :param num_cosines: number of cosines of the tau embedding (reference: 64)
    :param layer_norm: LayerNorm in the member MLPs (reference: True)
    """

    frequencies: th.Tensor  # buffer (registered in __init__)

    def __init__(
        self,
        n_members: int,
        in_dim: int,
        hidden_dims: List[int],
        embedding_dim: int = 512,
        num_cosines: int = 64,
        layer_norm: bool = True,
    ):
        super().__init__()
        self.n_members = n_members
        self.sa_embedding = _xavier_linear(in_dim, embedding_dim)
        self.tau_embedding = _xavier_linear(num_cosines, embedding_dim)
        self.register_buffer("frequencies", math.pi * th.arange(1, num_cosines + 1, dtype=th.float32), persistent=False)
        self.value = EnsembleMLP(n_members, embedding_dim, hidden_dims, 1, layer_norm=layer_norm)

    def cosine_embedding(self, taus: th.Tensor) -> th.Tensor:
        """``phi(tau)_i = cos(pi i tau)``, i = 1..num_cosines: ``(..., N)`` -> ``(..., N, num_cosines)``."""
        return th.cos(taus.unsqueeze(-1) * self.frequencies)

    def forward(self, x: th.Tensor, taus: th.Tensor) -> th.Tensor:
        """:param x: ``(*batch, in_dim)``
        :param taus: ``(..., N)``, broadcastable against ``batch`` (e.g. one row of taus per row of ``x``, or
            one set shared by a leading batch dimension)
        :return: the quantiles ``(K, *broadcast(batch, taus.shape[:-1]), N)``
        """
        e_x = self.sa_embedding(x).unsqueeze(-2)  # (*batch, 1, E)
        e_tau = self.tau_embedding(self.cosine_embedding(taus))  # (..., N, E)
        embedding = e_x * e_tau
        lead = embedding.shape[:-1]
        out = self.value(embedding.reshape(-1, embedding.shape[-1]))  # (K, M, 1)
        return out.reshape(self.n_members, *lead)


class QuantileCritic(EncodedNet):
    """``Z_k(s, a, tau)``: the critic's encoder followed by an :class:`ImplicitQuantileHead`; returns ``(K, ..., N)``."""

    def forward_features(self, features: th.Tensor, actions: th.Tensor, taus: th.Tensor) -> th.Tensor:  # type: ignore[override]
        return self.head(th.cat([features, actions], dim=-1), taus)


class IQNPolicy(OfflinePolicy):
    """Policy (all networks) of IQN, and its rejection-sampling policy ``pi_RS``.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (one Adam over all parameters)
    :param net_arch: hidden widths, one list for every network or a dict with keys among ``critic``, ``flow``
        (default 4 x 512 for each, as the reference)
    :param n_critics: ensemble size K of the critic (reference: 2)
    :param critic_layer_norm: LayerNorm in the critic's member MLPs (reference: True)
    :param actor_layer_norm: LayerNorm in the BC flow (reference: True)
    :param num_cosines: cosines of the tau embedding (reference: 64)
    :param embedding_dim: width of the critic's state-action and tau embeddings (reference: 512)
    :param num_samples: flow actions per state of ``pi_RS`` (reference: 16)
    :param num_quantiles: taus per candidate of ``pi_RS`` (reference: 16)
    :param flow_steps: Euler steps of the BC flow (reference: 10)
    :param quantile_agg: how ``pi_RS`` aggregates the members' quantiles: "mean" (reference) or "min"
    :param clip_flow_actions: clip to [-1, 1] after every Euler step (reference: True); else only at the end
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the quantile critic and
        the BC flow (and the targets' copies)
    """

    net_names = ("critic", "flow")
    target_names = ("critic_target",)
    algorithm_name = "IQN"
    fixed_noises: th.Tensor  # buffers (registered in __init__)
    midpoint_taus: th.Tensor

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    critic_layer_norm: bool
    actor_layer_norm: bool
    num_cosines: int
    embedding_dim: int
    num_samples: int
    num_quantiles: int
    flow_steps: int
    quantile_agg: str
    clip_flow_actions: bool

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        n_critics: int = 2,
        critic_layer_norm: bool = True,
        actor_layer_norm: bool = True,
        num_cosines: int = 64,
        embedding_dim: int = 512,
        num_samples: int = 16,
        num_quantiles: int = 16,
        flow_steps: int = 10,
        quantile_agg: str = "mean",
        clip_flow_actions: bool = True,
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics,
            critic_layer_norm=critic_layer_norm,
            actor_layer_norm=actor_layer_norm,
            num_cosines=num_cosines,
            embedding_dim=embedding_dim,
            num_samples=num_samples,
            num_quantiles=num_quantiles,
            flow_steps=flow_steps,
            quantile_agg=quantile_agg,
            clip_flow_actions=clip_flow_actions,
        )
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **base_kwargs)
        act, obs_space, scale, arch = self.action_dim, self.observation_space, self.normalize_images, self.arch
        enc = self.make_encoder()
        head = ImplicitQuantileHead(
            n_critics, enc.features_dim + act, arch["critic"], embedding_dim, num_cosines, layer_norm=critic_layer_norm
        )
        self.critic = QuantileCritic(enc, head, obs_space, scale)
        enc = self.make_encoder()
        self.flow = EncodedNet(
            enc, MLP(enc.features_dim + act + 1, arch["flow"], act, layer_norm=actor_layer_norm), obs_space, scale
        )
        # The target critic copies the critic with its encoder (the reference's deepcopy of the critic module).
        self.critic_target = self.make_target(self.critic)
        # predict(deterministic=True): fixed candidate noises and the quantile midpoints (see _predict).
        gen = th.Generator().manual_seed(DETERMINISTIC_NOISE_SEED)
        self.register_buffer("fixed_noises", th.randn(num_samples, act, generator=gen), persistent=False)
        self.register_buffer(
            "midpoint_taus", (th.arange(num_quantiles, dtype=th.float32) + 0.5) / num_quantiles, persistent=False
        )
        self.make_optimizer(lr_schedule)

    # ------------------------------------------------------------------------------------ flow policy
    def flow_actions_from_features(self, features: th.Tensor, noise: th.Tensor) -> th.Tensor:
        """Euler integration of the BC flow from ``x_0 = z`` (``flow_steps`` steps), clipped to [-1, 1] after
        every step (``clip_flow_actions``, the reference) or only at the end.

        :param features: ``enc(s)``, ``(M, F)``
        :param noise: ``z``, ``(M, A)``
        """
        velocity = partial(self.flow.forward_features, features)
        return euler_integrate(velocity, noise, self.flow_steps, clip_each_step=self.clip_flow_actions)

    def candidate_actions(self, flow_features: th.Tensor, noises: th.Tensor) -> th.Tensor:
        """The flow actions of ``pi_RS``: ``(B, F)`` features, ``(B, S, A)`` noises -> ``(B, S, A)``, one batched
        integration of ``B * S`` rows."""
        b, s, a = noises.shape
        features = flow_features.unsqueeze(1).expand(b, s, flow_features.shape[-1]).reshape(b * s, -1)
        return self.flow_actions_from_features(features, noises.reshape(b * s, a)).reshape(b, s, a)

    def aggregate(self, quantiles: th.Tensor) -> th.Tensor:
        """``agg_k Z_k``: mean (reference) or min over the members (the first dimension)."""
        return quantiles.min(dim=0).values if self.quantile_agg == "min" else quantiles.mean(dim=0)

    def candidate_scores(self, critic_features: th.Tensor, candidates: th.Tensor, taus: th.Tensor) -> th.Tensor:
        """``score(s, a_j) = mean_i agg_k Z_k(s, a_j, tau_i)`` with the online critic: ``(B, S)``.

        :param critic_features: ``enc(s)`` of the critic, ``(B, F)``
        :param candidates: ``(B, S, A)``
        :param taus: ``(S, N)``, one set per candidate index shared by the batch (as the reference), or ``(N,)``
        """
        b, s, _ = candidates.shape
        features = critic_features.unsqueeze(1).expand(b, s, critic_features.shape[-1])
        quantiles = self.critic.forward_features(features, candidates, taus).float()  # (K, B, S, N)
        return self.aggregate(quantiles).mean(dim=-1)

    @staticmethod
    def best_candidates(candidates: th.Tensor, scores: th.Tensor) -> th.Tensor:
        """``argmax_j score_j`` per state: ``(B, S, A)``, ``(B, S)`` -> ``(B, A)``."""
        # A gather with the index expanded to (B, 1, A): ONNX export keeps its batch dimension dynamic, where
        # take_along_dim's broadcast index fixed the file to the batch size of the export.
        index = scores.argmax(dim=1)[:, None, None].expand(-1, 1, candidates.shape[-1])
        return candidates.gather(1, index).squeeze(1)

    def rejection_sample_from_features(
        self, flow_features: th.Tensor, critic_features: th.Tensor, noises: th.Tensor, taus: th.Tensor
    ) -> th.Tensor:
        """``pi_RS(s)``: the best of ``S`` flow actions by :meth:`candidate_scores` (no gradient): ``(B, A)``.

        :param flow_features: ``enc(s)`` of the flow, ``(B, F)``
        :param critic_features: ``enc(s)`` of the critic, ``(B, F)``
        :param noises: the candidates' noises, ``(B, S, A)``
        :param taus: the scoring taus, ``(S, N)`` (or ``(N,)``)
        """
        with th.no_grad():
            candidates = self.candidate_actions(flow_features, noises)
            return self.best_candidates(candidates, self.candidate_scores(critic_features, candidates, taus))

    def encode_for_acting(self, obs: PyTorchObs) -> Tuple[th.Tensor, th.Tensor]:
        """``enc(s)`` of the flow and of the critic (one pass when the encoder is shared)."""
        flow_features = self.flow.encode(obs)
        critic_features = flow_features if self.share_features_extractor else self.critic.encode(obs)
        return flow_features, critic_features

    def rejection_sample(self, obs: PyTorchObs, noises: th.Tensor, taus: th.Tensor) -> th.Tensor:
        """``pi_RS(s)`` for given noises ``(B, S, A)`` and taus ``(S, N)``, actions in [-1, 1]."""
        with th.no_grad():
            flow_features, critic_features = self.encode_for_acting(obs)
            return self.rejection_sample_from_features(flow_features, critic_features, noises, taus)

    # ----------------------------------------------------------------------------------------- acting
    def deterministic_actions(self, obs: PyTorchObs) -> th.Tensor:
        """``pi_RS(s)`` with fixed numbers: the candidates' noises are one fixed set (drawn once from seed 0,
        the same for every state) and the scoring taus are the quantile midpoints ``(i - 1/2) / N``, so that
        the score is the midpoint rule for ``Q(s, a) = int_0^1 Z(s, a, tau) dtau``."""
        flow_features, critic_features = self.encode_for_acting(obs)
        b = flow_features.shape[0]
        noises = self.fixed_noises.unsqueeze(0).expand(b, self.num_samples, self.action_dim)
        return self.rejection_sample_from_features(flow_features, critic_features, noises, self.midpoint_taus)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        """Stochastic by default, as the reference evaluates (it ignores its temperature): fresh noises
        ``(B, S, A) ~ N(0, I)`` and taus ``(S, N) ~ U[0, 1)``. ``deterministic=True``: see
        :meth:`deterministic_actions` (one fixed action per state)."""
        if deterministic:
            return self.deterministic_actions(observation)
        flow_features, critic_features = self.encode_for_acting(observation)
        b, device = flow_features.shape[0], flow_features.device
        noises = th.randn(b, self.num_samples, self.action_dim, device=device)
        taus = th.rand(self.num_samples, self.num_quantiles, device=device)
        return self.rejection_sample_from_features(flow_features, critic_features, noises, taus)

    def acting_module(self) -> ActingModule:
        """``obs -> pi_RS(s)`` with the fixed noises and midpoint taus of ``deterministic=True`` (for export):
        the random numbers of a stochastic ``pi_RS`` (``S x A`` noises and ``S x N`` taus per state) do not fit
        the export's one noise input of the action's size."""
        return ActingModule(
            self.deterministic_actions,
            {"critic": self.critic, "flow": self.flow},
            takes_noise=False,
            action_dim=self.action_dim,
        )


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(IQNPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
