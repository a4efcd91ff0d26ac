"""Networks of IFQL and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy`` aliases.

As in the reference agent (``docs/algorithms.md``, IFQL), each network has its own encoder:

- ``value``: ``V(s)``, input ``enc(s)``, LayerNorm;
- ``critic``: ensemble ``Q_k(s, a)``, k = 1..K (K = 2), input ``[enc(s), a]``, LayerNorm, plus
  ``critic_target`` (a Polyak copy of the critic and its encoder);
- ``flow``: the BC flow velocity field ``v(s, x_t, t)``, input ``[enc(s), x_t, t]``, no LayerNorm.

The policy acts by rejection sampling: ``N = num_samples`` noises go through ``flow_steps`` Euler steps of the
flow, are clipped to [-1, 1], and the candidate with the highest ``min_k Q_k(s, a)`` (online critic) is taken.
"""

from __future__ import annotations

from functools import partial
from typing import Any, Dict, List, Optional, Union

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

from sb3_cfql.common.flow import euler_integrate
from sb3_cfql.common.networks import MLP, EnsembleMLP
from sb3_cfql.common.policies import ActingModule, CriticEnsemble, EncodedNet, OfflinePolicy, ValueNet, policy_aliases

#: Seed of the generator that draws the fixed candidate noises of ``predict(deterministic=True)``.
FIXED_NOISE_SEED = 0


class IFQLPolicy(OfflinePolicy):
    """Policy (all networks) of IFQL.

    ``predict(deterministic=False)`` (the reference's evaluation and online exploration) draws fresh
    candidate noises ``N(0, I)`` at every call. ``predict(deterministic=True)`` uses one fixed set of
    ``num_samples`` noises (the buffer ``fixed_noise``, drawn once from a generator seeded with
    ``FIXED_NOISE_SEED`` and saved with the model) for every state: the action is then a function of the state,
    still the best of ``num_samples`` flow samples by the critic. It is not the mode of the flow policy, which a
    flow does not expose.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (one Adam over all parameters)
    :param net_arch: hidden widths, one list for every network or a dict with keys among ``value``,
        ``critic``, ``flow`` (default 4 x 512 for each, as the reference)
    :param n_critics: ensemble size K of the critic (reference: 2)
    :param num_samples: number N of flow samples scored by the critic when acting (reference: 32)
    :param flow_steps: number M of Euler steps of the flow (reference: 10)
    :param layer_norm: LayerNorm in the value and critic networks (reference: True)
    :param actor_layer_norm: LayerNorm in the flow (reference: False)
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the value, the critic and
        the BC flow (and the target critic's copy)
    """

    net_names = ("value", "critic", "flow")
    target_names = ("critic_target",)
    algorithm_name = "IFQL"
    fixed_noise: th.Tensor

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    num_samples: int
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
        num_samples: int = 32,
        flow_steps: int = 10,
        layer_norm: bool = True,
        actor_layer_norm: bool = False,
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics,
            num_samples=num_samples,
            flow_steps=flow_steps,
            layer_norm=layer_norm,
            actor_layer_norm=actor_layer_norm,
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
        self.flow = EncodedNet(
            enc, MLP(enc.features_dim + act + 1, arch["flow"], act, layer_norm=actor_layer_norm), obs_space, scale
        )
        self.critic_target = self.make_target(self.critic)
        # Drawn from a private generator: building the policy consumes no draws of the global RNG for it.
        generator = th.Generator().manual_seed(FIXED_NOISE_SEED)
        self.register_buffer("fixed_noise", th.randn(num_samples, act, generator=generator))
        self.make_optimizer(lr_schedule)

    def encode_all(self, obs: PyTorchObs) -> Dict[str, th.Tensor]:
        """``enc(s)`` of every network (one pass of the shared encoder when ``share_features_extractor``)."""
        if self.share_features_extractor:
            shared = self.critic.encode(obs)
            return {name: shared for name in self.net_names}
        return {name: getattr(self, name).encode(obs) for name in self.net_names}

    # ----------------------------------------------------------------------------------------- acting
    @th.no_grad()
    def flow_actions_from_features(self, features: th.Tensor, noise: th.Tensor) -> th.Tensor:
        """Euler integration of the BC flow from ``x_0 = z`` over ``flow_steps`` steps, then clip (no gradient).

        :param features: ``enc(s)`` of the flow, one row per noise row
        :param noise: ``z``, ``(rows, action_dim)``
        """
        return euler_integrate(partial(self.flow.forward_features, features), noise, self.flow_steps)

    @th.no_grad()
    def candidate_actions(self, obs: PyTorchObs, noise: th.Tensor) -> th.Tensor:
        """The flow's actions for ``N`` noises per state, ``(B, N, action_dim)``: one Euler integration of
        ``B * N`` rows (each state encoded once, its features repeated for its ``N`` noises).

        :param obs: a batch of ``B`` observations
        :param noise: ``(B, N, action_dim)``
        """
        batch, n, act = noise.shape
        features = self.flow.encode(obs).repeat_interleave(n, dim=0)
        return self.flow_actions_from_features(features, noise.reshape(batch * n, act)).view(batch, n, act)

    @th.no_grad()
    def candidate_scores(self, obs: PyTorchObs, candidates: th.Tensor) -> th.Tensor:
        """``min_k Q_k(s, a_i)`` of each candidate with the online critic, ``(B, N)``.

        :param obs: a batch of ``B`` observations
        :param candidates: ``(B, N, action_dim)``
        """
        batch, n, act = candidates.shape
        features = self.critic.encode(obs).repeat_interleave(n, dim=0)
        qs = self.critic.forward_features(features, candidates.reshape(batch * n, act))  # (K, B * N)
        return qs.min(dim=0).values.view(batch, n)

    @th.no_grad()
    def best_actions(self, obs: PyTorchObs, noise: th.Tensor) -> th.Tensor:
        """``argmax_i min_k Q_k(s, a_i)`` over the candidates ``a_i`` of ``noise`` (``(B, N, action_dim)``), per
        state; ties go to the first candidate (as the reference's ``argmax``)."""
        candidates = self.candidate_actions(obs, noise)
        best = self.candidate_scores(obs, candidates).argmax(dim=1)  # (B,)
        index = best.view(-1, 1, 1).expand(-1, 1, candidates.shape[-1])
        return candidates.gather(1, index).squeeze(1)

    def fixed_best_actions(self, obs: PyTorchObs) -> th.Tensor:
        """The action of ``deterministic=True``: :meth:`best_actions` with the fixed noises for every state."""
        batch = _batch_size(obs)
        return self.best_actions(obs, self.fixed_noise.unsqueeze(0).expand(batch, -1, -1))

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        """The best of ``num_samples`` flow samples per state: fresh noises ``N(0, I)`` (default, the reference's
        evaluation) or the fixed ones (``deterministic=True``)."""
        if deterministic:
            return self.fixed_best_actions(observation)
        batch = _batch_size(observation)
        noise = th.randn(batch, self.num_samples, self.action_dim, device=self.fixed_noise.device)
        return self.best_actions(observation, noise)

    def acting_module(self) -> ActingModule:
        """``obs -> action``: the ``deterministic=True`` policy (fixed candidate noises inside the graph), for export."""
        return ActingModule(
            self.fixed_best_actions,
            {"flow": self.flow, "critic": self.critic},
            takes_noise=False,
            action_dim=self.action_dim,
        )


def _batch_size(obs: PyTorchObs) -> int:
    first = next(iter(obs.values())) if isinstance(obs, dict) else obs
    return first.shape[0]  # not int(): an exported (traced) graph keeps the batch size dynamic


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(IFQLPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
