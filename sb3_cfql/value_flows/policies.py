"""Networks of Value Flows (and Causal Value Flows) and the ``MlpPolicy`` / ``CnnPolicy`` / ``MultiInputPolicy``
aliases.

As in the reference agent (``docs/algorithms.md``, "Value Flows"):

- ``critic``: the return vector fields ``v_k(z, t | s, a)``, k = 1..K (K = 2), input ``[z, t, enc(s), a]``,
  LayerNorm, one scalar output each. The K fields are separate MLPs evaluated as one batched ensemble and share
  one encoder; ``critic_target`` is their Polyak copy, with one encoder of its own shared by the target fields;
- ``flow``: the BC flow velocity field ``v_beta(s, x_t, t)``, input ``[enc(s), x_t, t]``, LayerNorm, own encoder;
- ``actor``: the one-step policy ``mu(s, z)``, input ``[enc(s), z]``, LayerNorm, own encoder;
- ``discriminator`` (Causal Value Flows only): ``D(s, a)``, the size of the critic, own encoder.

The policy acts by rejection sampling (``extraction = "rs"``, the reference's offline evaluation): ``N``
BC-flow samples per state, scored by the one-step Q readout, the best taken; or with the one-step policy
(``extraction = "rpg"``, the reference's online phase). The algorithm sets ``extraction``.
"""

from __future__ import annotations

from functools import partial
from typing import Any, Dict, List, Optional, Tuple, Union, cast

import torch as th
from gymnasium import spaces
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch.func import jvp

from sb3_cfql.common.flow import euler_integrate
from sb3_cfql.common.networks import MLP, EnsembleMLP
from sb3_cfql.common.policies import ActingModule, EncodedNet, OfflinePolicy, policy_aliases

#: Seed of the generator that draws the fixed candidate noises of ``predict(deterministic=True)``.
FIXED_NOISE_SEED = 0
#: The policy extraction modes: rejection sampling, and the one-step policy (reparameterised policy gradient).
EXTRACTIONS = ("rs", "rpg")
AGGREGATIONS = ("mean", "min")


def aggregate(values: th.Tensor, how: str) -> th.Tensor:
    """``mean_k`` or ``min_k`` over the ensemble dimension 0 (the reference's ``q_agg`` / ``ret_agg``)."""
    return values.min(dim=0).values if how == "min" else values.mean(dim=0)


class ReturnFields(EncodedNet):
    """The ensemble of return vector fields ``v_k(z, t | s, a)``; returns ``(K, B)``.

    ``z`` and ``t`` are ``(B, 1)`` (the same for every field) or ``(K, B, 1)`` (one trajectory per field, as in
    Euler integration, where each field follows its own return).
    """

    def forward_features(  # type: ignore[override]
        self,
        features: th.Tensor,
        returns: th.Tensor,
        times: th.Tensor,
        actions: th.Tensor,
        detach_params: bool = False,
    ) -> th.Tensor:
        if returns.dim() == 3 or times.dim() == 3:
            k = returns.shape[0] if returns.dim() == 3 else times.shape[0]
            returns = returns.expand(k, *returns.shape[-2:])
            times = times.expand(k, *times.shape[-2:])
            features = features.expand(k, *features.shape)
            actions = actions.expand(k, *actions.shape)
        # Input order of the reference's ValueVectorField: [returns, times, observations, actions].
        inputs = th.cat([returns, times, features, actions], dim=-1)
        return self.head(inputs, detach_params=detach_params).squeeze(-1)


class ValueFlowsPolicy(OfflinePolicy):
    """Policy (all networks) of Value Flows.

    ``predict(deterministic=False)`` (the reference's evaluation and online exploration) draws fresh noises at
    every call. ``predict(deterministic=True)``: with rejection sampling, one fixed set of ``num_samples``
    candidate noises (the buffer ``fixed_noise``, drawn once from a generator seeded with ``FIXED_NOISE_SEED``)
    for every state and the Q readout's noise at 0 (for a trained field the one-step readout ``eps + v(eps, 0)``
    estimates the mean return whatever ``eps``; 0 is its centre); with the one-step policy, ``z = 0``. The
    action is then a function of the state; it is not the mode of the flow policy, which a flow does not expose.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule (one Adam over all parameters)
    :param net_arch: hidden widths, one list for every network or a dict with keys among ``critic``, ``flow``,
        ``actor`` (and ``discriminator`` for Causal Value Flows); default 4 x 512 for each, as the reference
    :param n_critics: number K of return vector fields (reference: 2)
    :param num_samples: number N of BC-flow samples scored when acting by rejection sampling (reference: 16)
    :param flow_steps: number M of Euler steps of the BC flow and of the return flows (reference: 10)
    :param q_agg: aggregation of the K Q readouts when scoring candidates, "mean" or "min"
    :param clip_flow_actions: clip the BC flow's actions to [-1, 1] after every Euler step (reference: True);
        otherwise once at the end
    :param clip_flow_returns: clip returns to ``[R_min, R_max]`` (the Q readout, and every Euler step of the
        return flows; reference: True)
    :param value_layer_norm: LayerNorm in the return vector fields (reference: True)
    :param actor_layer_norm: LayerNorm in the BC flow and the one-step policy (reference: True)
    :param extraction: how the policy acts, "rs" (rejection sampling) or "rpg" (the one-step policy); the algorithm
        sets it (``policy_extraction``), and a policy saved on its own keeps it
    :param base_kwargs: the encoder and optimizer arguments of :class:`~sb3_cfql.common.policies.OfflinePolicy`
        (``features_extractor_class``, ``features_extractor_kwargs``, ``share_features_extractor``,
        ``normalize_images``, ``optimizer_class``, ``optimizer_kwargs``): one encoder each for the return fields, the BC
        flow and the one-step policy (and the target fields' copy)
    """

    net_names: Tuple[str, ...] = ("critic", "flow", "actor")
    target_names = ("critic_target",)
    algorithm_name = "ValueFlows"
    fixed_noise: th.Tensor
    return_bounds: th.Tensor
    critic: ReturnFields  # the networks (made in _build)
    critic_target: ReturnFields

    # the constructor's own arguments, kept by keep_arguments
    n_critics: int
    num_samples: int
    flow_steps: int
    q_agg: str
    clip_flow_actions: bool
    clip_flow_returns: bool
    value_layer_norm: bool
    actor_layer_norm: bool
    extraction: str

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        n_critics: int = 2,
        num_samples: int = 16,
        flow_steps: int = 10,
        q_agg: str = "mean",
        clip_flow_actions: bool = True,
        clip_flow_returns: bool = True,
        value_layer_norm: bool = True,
        actor_layer_norm: bool = True,
        extraction: str = "rs",
        **base_kwargs: Any,
    ):
        self.keep_arguments(
            n_critics=n_critics,
            num_samples=num_samples,
            flow_steps=flow_steps,
            q_agg=q_agg,
            clip_flow_actions=clip_flow_actions,
            clip_flow_returns=clip_flow_returns,
            value_layer_norm=value_layer_norm,
            actor_layer_norm=actor_layer_norm,
        )
        if extraction not in EXTRACTIONS:
            raise ValueError(f"{self.algorithm_name}: extraction must be one of {EXTRACTIONS}, got {extraction!r}")
        # How the policy acts: "rs" (rejection sampling) or "rpg" (the one-step policy); set by the algorithm, and
        # saved with a policy saved on its own.
        self.keep_arguments(extraction=extraction)
        super().__init__(observation_space, action_space, lr_schedule, net_arch=net_arch, **base_kwargs)
        self._build_networks()
        # Drawn from a private generator: building the policy consumes no draws of the global RNG for it.
        generator = th.Generator().manual_seed(FIXED_NOISE_SEED)
        self.register_buffer("fixed_noise", th.randn(num_samples, self.action_dim, generator=generator))
        # [R_min, R_max] = [min r, max r] / (1 - gamma) of the training data; unbounded until the algorithm sets it.
        self.register_buffer("return_bounds", th.tensor([-float("inf"), float("inf")]))
        self.make_optimizer(lr_schedule)

    def _build_networks(self) -> None:
        act, obs_space, scale, arch = self.action_dim, self.observation_space, self.normalize_images, self.arch
        enc = self.make_encoder()
        self.critic = ReturnFields(
            enc,
            EnsembleMLP(
                self.n_critics,
                1 + 1 + enc.features_dim + act,
                arch["critic"],
                1,
                layer_norm=self.value_layer_norm,
                forward_ad=True,  # differentiated by torch.func.jvp (the confidence weight)
            ),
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
        self._build_extra_networks()
        # The target fields copy the fields with their (shared) encoder.
        self.critic_target = self.make_target(self.critic)

    def _build_extra_networks(self) -> None:
        """Networks a subclass adds (built before the target copy, so that they draw their initial weights in a
        fixed order after the reference's three)."""

    def encode_all(self, obs: PyTorchObs, names: Optional[Tuple[str, ...]] = None) -> Dict[str, th.Tensor]:
        """``enc(s)`` of the networks ``names`` (default all; one pass of the shared encoder when
        ``share_features_extractor``)."""
        nets = [name for name in (names or self.net_names) if getattr(self, name, None) is not None]
        if self.share_features_extractor:
            shared = self.critic.encode(obs)
            return {name: shared for name in nets}
        return {name: getattr(self, name).encode(obs) for name in nets}

    #: the networks rejection sampling reads for the critic's next actions
    rs_nets: Tuple[str, ...] = ("critic", "flow")

    def rs_acting_nets(self) -> Tuple[str, ...]:
        """The networks rejection sampling reads when the policy acts (Value Flows: :attr:`rs_nets`)."""
        return self.rs_nets

    def acting_nets(self) -> Tuple[str, ...]:
        """The networks the acting policy reads (rejection sampling: :meth:`rs_acting_nets`; the one-step policy:
        ``actor``)."""
        return ("actor",) if self.extraction == "rpg" else self.rs_acting_nets()

    # ------------------------------------------------------------------------------------------ returns
    def set_return_bounds(self, low: float, high: float) -> None:
        """Set ``[R_min, R_max]``, the clipping range of the returns (saved with the policy's state)."""
        self.return_bounds.copy_(th.tensor([float(low), float(high)]))

    def clip_returns(self, returns: th.Tensor) -> th.Tensor:
        """``clip(returns, R_min, R_max)`` when ``clip_flow_returns`` (identity otherwise)."""
        if not self.clip_flow_returns:
            return returns
        return th.clamp(returns, self.return_bounds[0], self.return_bounds[1])

    def q_readout(
        self,
        fields: ReturnFields,
        features: th.Tensor,
        actions: th.Tensor,
        noise: th.Tensor,
        detach_params: bool = False,
    ) -> th.Tensor:
        """The Q readout ``Q_k(s, a) = clip(eps + v_k(eps, 0 | s, a), R_min, R_max)``: one Euler step of each
        return flow from ``eps`` (the reference's Q, not the 10-step flow); ``(K, B)``.

        :param fields: the return fields (online or target)
        :param features: their encoder's output ``enc(s)``, ``(B, F)``
        :param actions: ``a``, ``(B, action_dim)``
        :param noise: ``eps``, ``(B, 1)``
        :param detach_params: cut the fields' parameters from the graph (the actor's Q term: ``dQ/da`` only)
        """
        values = fields.forward_features(features, noise, th.zeros_like(noise), actions, detach_params=detach_params)
        return self.clip_returns(noise.squeeze(-1) + values.to(noise.dtype))

    def flow_returns(
        self,
        fields: ReturnFields,
        features: th.Tensor,
        actions: th.Tensor,
        noise: th.Tensor,
        end_times: Optional[th.Tensor] = None,
        steps: Optional[int] = None,
        with_jvp: bool = False,
        detach_params: bool = False,
    ) -> Union[th.Tensor, Tuple[th.Tensor, th.Tensor]]:
        """``Phi_k(eps; s, a; t_e)``: ``M`` Euler steps of each return field from ``z_0 = eps`` to ``t_e``,
        ``z <- clip(z + (t_e / M) v_k(z, i t_e / M | s, a), R_min, R_max)``; ``(K, B)``.

        With ``with_jvp`` also ``d Phi_k / d eps`` by forward-mode differentiation along the same steps,
        ``g <- g + (t_e / M) (d v_k / d z) g`` from ``g = 1``, the clipping ignored (as the reference's ``jax.jvp``).

        :param fields: the return fields (online or target)
        :param features: their encoder's output, ``(B, F)``
        :param actions: ``(B, action_dim)``
        :param noise: ``eps``, ``(B, 1)``, the same start for every field
        :param end_times: ``t_e``, ``(B, 1)`` (default 1: the full flow)
        :param steps: number M of Euler steps (default ``flow_steps``)
        :param with_jvp: also return the derivative with respect to ``eps``
        :param detach_params: cut the fields' parameters from the graph (gradients reach ``actions`` only)
        """
        steps = self.flow_steps if steps is None else steps
        k = self.n_critics
        if end_times is None:
            end_times = th.ones_like(noise)
        step = (end_times / steps).expand(k, *noise.shape)
        returns = noise.unsqueeze(0).repeat(k, 1, 1)  # one trajectory per field (dense: forward AD needs it)
        tangent = th.ones_like(returns)

        def velocity(z: th.Tensor, t: th.Tensor) -> th.Tensor:
            return (
                fields.forward_features(features, z, t, actions, detach_params=detach_params).unsqueeze(-1).to(z.dtype)
            )

        for i in range(steps):
            times = i * step
            if with_jvp:
                v, dv = cast(Tuple[th.Tensor, th.Tensor], jvp(partial(velocity, t=times), (returns,), (tangent,)))
                tangent = tangent + step * dv
            else:
                v = velocity(returns, times)
            returns = returns + step * v
            if self.clip_flow_returns:
                returns = self.clip_returns(returns)
        if with_jvp:
            return returns.squeeze(-1), tangent.squeeze(-1)
        return returns.squeeze(-1)

    # ----------------------------------------------------------------------------------------- acting
    @th.no_grad()
    def flow_actions_from_features(self, features: th.Tensor, noise: th.Tensor) -> th.Tensor:
        """The BC flow's actions: ``flow_steps`` Euler steps from ``x_0 = z``, clipped to [-1, 1] after every step
        (``clip_flow_actions``, the reference) or at the end; no gradient.

        :param features: ``enc(s)`` of the flow, one row per noise row
        :param noise: ``z``, ``(rows, action_dim)``
        """
        return euler_integrate(
            partial(self.flow.forward_features, features), noise, self.flow_steps, clip_each_step=self.clip_flow_actions
        )

    def one_step_actions(self, obs: PyTorchObs, noise: th.Tensor) -> th.Tensor:
        """``clip(mu(s, z), -1, 1)``: the one-step policy's action for noise ``z``."""
        return self.actor(obs, noise).clamp(-1.0, 1.0)

    @th.no_grad()
    def candidate_scores(
        self, features: Dict[str, th.Tensor], candidates: th.Tensor, q_noise: th.Tensor, n: int
    ) -> th.Tensor:
        """``q_agg_k Q_k(s, a_i)`` of each candidate by the online fields' Q readout, ``(B * N,)``.

        :param features: ``enc(s)`` of the networks (``B`` rows each)
        :param candidates: ``(B * N, action_dim)``, the ``N`` candidates of each state in consecutive rows
        :param q_noise: the readout's ``eps``, ``(B * N, 1)``
        :param n: ``N``
        """
        critic_features = features["critic"].repeat_interleave(n, dim=0)
        return aggregate(self.q_readout(self.critic, critic_features, candidates, q_noise), self.q_agg)

    def acting_scores(
        self, features: Dict[str, th.Tensor], candidates: th.Tensor, q_noise: th.Tensor, n: int
    ) -> th.Tensor:
        """The candidates' scores when the policy acts (Value Flows: :meth:`candidate_scores`; Causal Value Flows
        may score them with its causal value instead). The critic's next actions always use
        :meth:`candidate_scores`."""
        return self.candidate_scores(features, candidates, q_noise, n)

    @th.no_grad()
    def rs_actions_from_features(
        self, features: Dict[str, th.Tensor], noise: th.Tensor, q_noise: th.Tensor, scores: Optional[Any] = None
    ) -> th.Tensor:
        """``pi_RS(s)``: the best of ``N`` BC-flow samples per state, ``argmax_i q_agg_k Q_k(s, a_i)`` (ties to the
        first, as the reference's ``argmax``). All ``B * N`` candidates go through one batched pass.

        :param features: ``enc(s)`` of the networks (``B`` rows each)
        :param noise: the candidates' noises, ``(B, N, action_dim)``
        :param q_noise: the readout's ``eps``, ``(B, N, 1)``
        :param scores: the scoring function, with the signature of :meth:`candidate_scores` (its default)
        """
        batch, n, act = noise.shape
        flow_features = features["flow"].repeat_interleave(n, dim=0)
        candidates = self.flow_actions_from_features(flow_features, noise.reshape(batch * n, act))
        score = self.candidate_scores if scores is None else scores
        values = score(features, candidates, q_noise.reshape(batch * n, 1), n).view(batch, n)
        best = values.argmax(dim=1)
        return candidates.view(batch, n, act)[th.arange(batch, device=best.device), best]

    def rs_actions(self, obs: PyTorchObs, noise: th.Tensor, q_noise: th.Tensor) -> th.Tensor:
        """The acting policy's :meth:`rs_actions_from_features` from observations (scored by :meth:`acting_scores`)."""
        with th.no_grad():
            return self.rs_actions_from_features(
                self.encode_all(obs, self.rs_acting_nets()), noise, q_noise, scores=self.acting_scores
            )

    def fixed_rs_actions(self, obs: PyTorchObs) -> th.Tensor:
        """The action of ``deterministic=True`` by rejection sampling: the fixed candidate noises for every state and
        the readout's noise at 0."""
        batch = _batch_size(obs)
        noise = self.fixed_noise.unsqueeze(0).expand(batch, -1, -1)
        q_noise = th.zeros(batch, self.num_samples, 1, device=self.fixed_noise.device)
        return self.rs_actions(obs, noise, q_noise)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        batch = _batch_size(observation)
        device = self.fixed_noise.device
        if self.extraction == "rpg":
            shape = (batch, self.action_dim)
            noise = th.zeros(shape, device=device) if deterministic else th.randn(shape, device=device)
            return self.one_step_actions(observation, noise)
        if deterministic:
            return self.fixed_rs_actions(observation)
        noise = th.randn(batch, self.num_samples, self.action_dim, device=device)
        q_noise = th.randn(batch, self.num_samples, 1, device=device)
        return self.rs_actions(observation, noise, q_noise)

    def acting_module(self) -> ActingModule:
        """The acting policy for export: with rejection sampling ``obs -> action``, the ``deterministic=True`` policy
        (fixed candidate noises inside the graph); with the one-step policy ``(obs, z) -> clip(mu(s, z))``."""
        if self.extraction == "rpg":
            return ActingModule(
                self.one_step_actions, {"actor": self.actor}, takes_noise=True, action_dim=self.action_dim
            )
        nets = {name: getattr(self, name) for name in self.acting_nets() if getattr(self, name, None) is not None}
        return ActingModule(self.fixed_rs_actions, nets, takes_noise=False, action_dim=self.action_dim)


def _batch_size(obs: PyTorchObs) -> int:
    """The batch size (not cast with ``int``: a traced export keeps it dynamic)."""
    first = next(iter(obs.values())) if isinstance(obs, dict) else obs
    return first.shape[0]


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(ValueFlowsPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]
