"""Causal Value Flows (the CFQL paper's appendix): Value Flows with CFQL's causal objective.

The causal part is the package's shared one (:class:`~sb3_cfql.common.causal.CausalObjective`): a discriminator
``D(s, a)`` (the size of the critic) between the BC flow's actions (positives) and the extracted policy's
actions (negatives), its loss with CFQL's decaying coefficient, and the reweighted value
``q = w * mean_k Q_k + (1 - w) * min_k Q_k``, ``w = stopgrad(sigmoid(D(s, a)))``. Here ``Q_k`` are returns
sampled by Euler integration of the K return fields, ``Phi_k(eps; s, a; 1)``, as the appendix states. Where the
appendix is silent (``docs/algorithms.md``, "Causal Value Flows"), the choices are parameters:

- ``causal_in``: which value takes the reweighting. "actor" (the one-step policy's Q term, as CFQL's actor) or
  "actor+acting" (default; also the scores of rejection sampling when the policy acts). Value Flows acts offline
  by rejection sampling among BC-flow samples, which the one-step policy never enters: with "actor" alone the
  offline policy would act exactly as Value Flows'. The critic's next actions keep Value Flows' scores (the
  appendix: "other parts of value flows stay unchanged").
- ``causal_return_steps``: the Euler steps of the sampled returns (default ``flow_steps``, the return flow's own
  ``Phi``; 1 gives the one-step Q readout, since one step from ``eps`` is ``eps + v(eps, 0)``).
- ``n_critics``: any number of return fields (the reference hard-codes two); ``mean_k`` and ``min_k`` run over
  all of them.
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar, Dict, NamedTuple, Optional, Tuple, Type, Union, cast

import torch as th
from gymnasium import spaces
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, ReplayBufferSamples, Schedule

from sb3_cfql.common.causal import CausalObjective, make_discriminator
from sb3_cfql.common.policies import EncodedNet, policy_aliases
from sb3_cfql.common.validation import check_arguments
from sb3_cfql.value_flows.policies import ValueFlowsPolicy
from sb3_cfql.value_flows.value_flows import ValueFlows

#: ``causal_in``: the values that take the causal reweighting.
CAUSAL_IN = ("actor", "actor+acting")


class CausalValueFlowsInputs(NamedTuple):
    """The inputs of one Causal Value Flows update: Value Flows' random numbers (:class:`ValueFlowsInputs`, the
    same fields in the same order) and the causal part's per-step values."""

    next_actions: th.Tensor  #: the candidate noises of the next actions' rejection sampling, (B, N, A)
    next_q: th.Tensor  #: their Q readout's ``eps``, (B, N, 1)
    jvp: th.Tensor  #: the confidence weight's ``eps'``, (B, 1)
    returns: th.Tensor  #: the return flows' ``eps``, (B, 1)
    times: th.Tensor  #: their times ``t``, (B, 1)
    q: th.Tensor  #: the logged Q readout's ``eps``, (B, 1)
    x0: th.Tensor  #: flow-matching source, (B, A)
    t: th.Tensor  #: flow-matching times, (B, 1)
    actor: th.Tensor  #: the one-step policy's noise ``z``, (B, A)
    actor_q: th.Tensor  #: the ``eps`` of its sampled returns ``Phi_k(eps; s, a_pi; 1)``, (B, 1)
    disc_coef: Union[float, th.Tensor] = 1.0  #: the discriminator coefficient ``c_t`` of this step
    #: per row 1.0 where the causal objective applies, 0.0 where Value Flows' plain one does (the balanced online
    #: objective); ``None``: every row follows ``causal``
    causal_mask: Optional[th.Tensor] = None


class CausalValueFlowsPolicy(ValueFlowsPolicy):
    """Policy of Causal Value Flows: Value Flows' networks and the discriminator ``D(s, a)``.

    With ``causal`` and ``causal_in="actor+acting"``, rejection sampling scores each candidate ``a_i`` (when acting)
    by ``w_i * mean_k Phi_k(eps_i; s, a_i; 1) + (1 - w_i) * min_k Phi_k(eps_i; s, a_i; 1)``,
    ``w_i = sigmoid(D(s, a_i))``, instead of the Q readout.

    :param causal: build the discriminator (without it the policy is Value Flows')
    :param causal_in: "actor" or "actor+acting" (see the module docstring)
    :param causal_return_steps: Euler steps of the sampled returns ``Phi_k`` (default ``flow_steps``)
    :param discriminator_layer_norm: LayerNorm in the discriminator (CFQL: True)
    :param kwargs: the arguments of :class:`~sb3_cfql.value_flows.policies.ValueFlowsPolicy`; a ``net_arch`` dict
        without a ``discriminator`` entry gives it the critic's widths
    """

    net_names = ("critic", "flow", "actor", "discriminator")
    algorithm_name = "CausalValueFlows"

    # the constructor's own arguments, kept by keep_arguments
    causal: bool
    causal_in: str
    causal_return_steps: Optional[int]
    discriminator_layer_norm: bool

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        causal: bool = True,
        causal_in: str = "actor+acting",
        causal_return_steps: Optional[int] = None,
        discriminator_layer_norm: bool = True,
        **kwargs: Any,
    ):
        self.keep_arguments(
            causal=causal,
            causal_in=causal_in,
            causal_return_steps=causal_return_steps,
            discriminator_layer_norm=discriminator_layer_norm,
        )
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)

    def _build_extra_networks(self) -> None:
        self.discriminator = None
        if self.causal:
            # The size of the critic (the appendix), unless net_arch names the discriminator's own widths.
            named = isinstance(self.net_arch, dict) and "discriminator" in self.net_arch
            hidden = self.arch["discriminator"] if named else self.arch["critic"]
            self.discriminator = make_discriminator(self, hidden, layer_norm=self.discriminator_layer_norm)

    @property
    def causal_acting(self) -> bool:
        """Whether acting by rejection sampling scores the candidates with the causal value."""
        return self.discriminator is not None and self.causal_in == "actor+acting"

    def sampled_returns(
        self, features: th.Tensor, actions: th.Tensor, noise: th.Tensor, detach_params: bool = False
    ) -> th.Tensor:
        """``Q_k = Phi_k(eps; s, a; 1)`` of the online fields, ``causal_return_steps`` Euler steps, ``(K, B)``."""
        return cast(
            th.Tensor,
            self.flow_returns(
                self.critic, features, actions, noise, steps=self.causal_return_steps, detach_params=detach_params
            ),
        )

    def rs_acting_nets(self) -> Tuple[str, ...]:
        return self.rs_nets + ("discriminator",) if self.causal_acting else self.rs_nets

    @th.no_grad()
    def acting_scores(
        self, features: Dict[str, th.Tensor], candidates: th.Tensor, q_noise: th.Tensor, n: int
    ) -> th.Tensor:
        """The causal value of each candidate (``causal_acting``), else Value Flows' Q readout; ``(B * N,)``."""
        if not self.causal_acting:
            return self.candidate_scores(features, candidates, q_noise, n)
        qs = self.sampled_returns(features["critic"].repeat_interleave(n, dim=0), candidates, q_noise)
        disc = self.discriminator
        assert disc is not None
        logits = disc.forward_features(features["discriminator"].repeat_interleave(n, dim=0), candidates).squeeze(-1)
        return CausalObjective.causal_q(qs, CausalObjective.factual_weight(logits.float()))


#: ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"`` (:func:`~sb3_cfql.common.policies.policy_aliases`)
POLICY_ALIASES = policy_aliases(CausalValueFlowsPolicy)
MlpPolicy = POLICY_ALIASES["MlpPolicy"]
CnnPolicy = POLICY_ALIASES["CnnPolicy"]
MultiInputPolicy = POLICY_ALIASES["MultiInputPolicy"]


class CausalValueFlows(CausalObjective, ValueFlows):
    """
    Causal Value Flows (Li, Zhang & Bareinboim, ICML 2026, appendix): Value Flows whose value of the extracted
    policy's actions is CFQL's causal lower bound ``w * mean_k Q_k + (1 - w) * min_k Q_k``, with ``Q_k`` sampled from
    the return fields by Euler integration and ``w`` the discriminator's belief that the action is the data's.

    ``causal=False`` is Value Flows exactly (no discriminator; the same networks, random numbers and updates for
    the same seed). Takes every argument of :class:`~sb3_cfql.value_flows.value_flows.ValueFlows`, and:

    :param policy: the policy model ("MlpPolicy", "CnnPolicy", "MultiInputPolicy" or a class)
    :param env: the environment (used for its spaces, to find the matching OGBench dataset, and online)
    :param disc_coef: initial coefficient c of the discriminator loss (CFQL's default 1; at least 1 with ``disc_decay``)
    :param disc_decay: decay it as CFQL, ``c_t = max(1, c * exp(-2 * min(progress, 1)))``
    :param disc_decay_steps: offline steps over which ``progress`` runs from 0 to 1 (``None``: the first ``learn``'s)
    :param causal: the causal objective on (True) or Value Flows (False; the other causal arguments then stay at
        their defaults)
    :param causal_in: which value takes the reweighting: "actor" (the one-step policy's Q term) or "actor+acting"
        (also rejection sampling's scores when acting; default). See the module docstring for why
    :param causal_return_steps: Euler steps of the sampled returns ``Q_k`` (default ``flow_steps``; 1 is the
        one-step Q readout)
    :param kwargs: the other arguments of :class:`~sb3_cfql.value_flows.value_flows.ValueFlows`
    """

    policy_aliases: ClassVar[Dict[str, Type[BasePolicy]]] = POLICY_ALIASES
    Inputs = CausalValueFlowsInputs
    policy: CausalValueFlowsPolicy
    plain_objective: ClassVar[str] = "value_flows"
    val_loss_keys: ClassVar[Tuple[str, ...]] = ValueFlows.val_loss_keys + ("disc_loss",)

    def __init__(
        self,
        policy: Union[str, Type[CausalValueFlowsPolicy]],
        env: Union[GymEnv, str],
        dataset: Any = None,
        val_dataset: Any = None,
        disc_coef: float = 1.0,
        disc_decay: bool = True,
        disc_decay_steps: Optional[int] = None,
        causal: bool = True,
        causal_in: str = "actor+acting",
        causal_return_steps: Optional[int] = None,
        alpha: float = 10.0,
        bcfm_lambda: float = 1.0,
        dcfm_lambda: float = 1.0,
        confidence_weight_temp: float = 0.3,
        ret_agg: str = "mean",
        q_agg: str = "mean",
        n_critics: int = 2,
        num_samples: int = 16,
        flow_steps: int = 10,
        clip_flow_actions: bool = True,
        clip_flow_returns: bool = True,
        min_reward: Optional[float] = None,
        max_reward: Optional[float] = None,
        normalize_q_loss: bool = False,
        policy_extraction: str = "auto",
        learning_rate: Union[float, Schedule] = 3e-4,
        batch_size: int = 256,
        gamma: float = 0.99,
        tau: float = 0.005,
        frame_stack: Optional[int] = None,
        p_aug: Optional[float] = None,
        buffer_size: int = 1_000_000,
        learning_starts: int = 0,
        train_freq: Union[int, Tuple[int, str]] = 1,
        gradient_steps: int = 1,
        action_noise: Optional[ActionNoise] = None,
        success_timing: str = "post",
        confounder: Any = None,
        storage_device: str = "cpu",
        check_finite: bool = True,
        torch_compile: Union[bool, str, Dict[str, Any]] = "auto",
        precision: str = "fp32",
        policy_kwargs: Optional[Dict[str, Any]] = None,
        stats_window_size: int = 100,
        tensorboard_log: Optional[str] = None,
        verbose: int = 0,
        seed: Optional[int] = None,
        device: Union[th.device, str] = "auto",
        _init_setup_model: bool = True,
    ):
        check_arguments(type(self), locals())
        self.causal_in = causal_in
        self.causal_return_steps = causal_return_steps
        arguments = locals()
        names = [name for name in inspect.signature(ValueFlows.__init__).parameters if name != "self"]
        kwargs: Dict[str, Any] = dict({name: arguments[name] for name in names}, _init_setup_model=False)
        super().__init__(**kwargs)
        self._init_causal(causal, disc_coef, disc_decay, disc_decay_steps)
        if _init_setup_model:
            self._setup_model()

    def _policy_build_kwargs(self) -> Dict[str, Any]:
        kwargs = super()._policy_build_kwargs()
        kwargs.update(causal=self.causal, causal_in=self.causal_in, causal_return_steps=self.causal_return_steps)
        return kwargs

    # -------------------------------------------------------------------------------------- losses
    def actor_values(
        self,
        features: Dict[str, th.Tensor],
        policy_actions: th.Tensor,
        flow_actions: th.Tensor,
        noise: th.Tensor,
        causal_mask: Optional[th.Tensor] = None,
    ) -> Tuple[th.Tensor, Dict[str, th.Tensor]]:
        """The causal value of the one-step policy's actions, from the shared :meth:`causal_objective`: ``Q_k`` are
        the returns ``Phi_k(eps; s, a_pi; 1)`` sampled from the online fields (parameters and encoder frozen; the
        gradient reaches ``a_pi`` through the Euler steps), the discriminator's positives the BC flow's actions for
        the same noise, its negatives ``a_pi``. Without the causal objective: Value Flows' Q readout."""
        if not self.uses_causal:
            return super().actor_values(features, policy_actions, flow_actions, noise)
        policy = self.policy
        qs = policy.sampled_returns(features["critic"].detach(), policy_actions, noise, detach_params=True)
        return self.causal_objective(
            cast(EncodedNet, policy.discriminator),
            features["discriminator"],
            flow_actions,
            policy_actions,
            qs,
            causal_mask,
        )

    def compute_losses(self, batch: ReplayBufferSamples, inputs: CausalValueFlowsInputs) -> Dict[str, th.Tensor]:  # type: ignore[override]
        """Value Flows' losses with the causal value in the actor's Q term, plus ``c_t * L_D``.

        :param batch: the minibatch
        :param inputs: the update's random numbers, ``disc_coef`` (the coefficient ``c_t`` of the discriminator loss
            for this step) and ``causal_mask`` (:class:`CausalValueFlowsInputs`, from ``update_inputs``)
        """
        noises = inputs._asdict()
        disc_coef, causal_mask = noises.pop("disc_coef"), noises.pop("causal_mask")
        use_causal = self.uses_causal
        features = self.policy.encode_all(batch.observations)
        losses = self.critic_loss(features, batch, noises)
        losses.update(self.actor_loss(features, batch.actions, noises, causal_mask if use_causal else None))
        total = losses["critic_loss"] + losses["actor_loss"]
        if use_causal:
            total = total + disc_coef * losses["disc_loss"]
        losses["total_loss"] = total
        return losses
