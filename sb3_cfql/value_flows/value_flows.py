"""Value Flows (Dong et al., 2025) on the package's offline base, as the CFQL paper's baseline.

A flow-matching model of the return distribution: K return vector fields ``v_k(z, t | s, a)`` transport
``N(0, 1)`` to the distribution of the return, trained by a bootstrapped (BCFM) and a distributional (DCFM)
conditional flow-matching loss, weighted by the flow's own uncertainty (a forward-mode Jacobian of the flow).
Its Q is a one-step readout of the fields. A BC flow gives candidate actions; the policy acts by rejection
sampling among them (offline) or with a one-step policy distilled from the BC flow and pushed up the Q
readout (online). Each loss is a named method that reads against ``docs/algorithms.md`` (Value Flows). As in
the reference agent, every loss of an update comes from the same pre-update parameters, one Adam step
updates all networks and the target fields are Polyak-averaged with the pre-update fields.
"""

from __future__ import annotations

import pathlib
from functools import partial
from typing import Any, ClassVar, Dict, NamedTuple, Optional, Tuple, Type, Union, cast

import numpy as np
import torch as th
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, ReplayBufferSamples, Schedule

from sb3_cfql.common.flow import flow_matching_loss
from sb3_cfql.common.inputs import normal, uniform
from sb3_cfql.common.offline_algorithm import OfflineAlgorithm
from sb3_cfql.common.validation import check_arguments
from sb3_cfql.value_flows.policies import EXTRACTIONS, POLICY_ALIASES, ValueFlowsPolicy, aggregate

#: ``policy_extraction``: "auto" (the reference's main loop: rejection sampling offline, the one-step policy
#: once the online phase has begun), or one of them throughout.
POLICY_EXTRACTIONS = ("auto",) + EXTRACTIONS


class ValueFlowsInputs(NamedTuple):
    """The inputs of one Value Flows update: its random numbers, in the order :meth:`ValueFlows.draw_noises` draws
    them (the reference's order)."""

    next_actions: th.Tensor  #: the candidate noises of the next actions' rejection sampling, (B, N, A)
    next_q: th.Tensor  #: their Q readout's ``eps``, (B, N, 1)
    jvp: th.Tensor  #: the confidence weight's ``eps'`` (the start of the differentiated flow), (B, 1)
    returns: th.Tensor  #: the return flows' ``eps`` (BCFM and DCFM), (B, 1)
    times: th.Tensor  #: their times ``t ~ U[0, 1)``, (B, 1)
    q: th.Tensor  #: the logged Q readout's ``eps``, (B, 1)
    x0: th.Tensor  #: flow-matching source ``N(0, I)``, (B, A)
    t: th.Tensor  #: flow-matching times ``U[0, 1)``, (B, 1)
    actor: th.Tensor  #: the one-step policy's noise ``z`` (also the distillation target's), (B, A)
    actor_q: th.Tensor  #: its Q readout's ``eps``, (B, 1)


class ValueFlows(OfflineAlgorithm):
    """
    Value Flows (Dong, Zheng et al., 2025): a flow-matching model of the return distribution, as the reference
    agent the CFQL paper compares with.

    ``learn`` trains offline from a dataset (one gradient step per timestep). ``predict`` acts by rejection
    sampling (the best of ``num_samples`` BC-flow samples under the Q readout) offline and with the one-step
    policy once ``learn_online`` has begun (``policy_extraction="auto"``), as the reference. Evaluation is
    stochastic (fresh noise), as the reference's.

    :param policy: the policy model ("MlpPolicy", "CnnPolicy", "MultiInputPolicy" or a class)
    :param env: the environment (used for its spaces, to find the matching OGBench dataset, and online)
    :param dataset: offline data (see :class:`~sb3_cfql.common.offline_algorithm.OfflineAlgorithm`)
    :param val_dataset: validation data (default: the ``-val`` file next to the dataset when it exists)
    :param alpha: weight of the distillation term of the one-step policy (reference: 10)
    :param bcfm_lambda: weight lambda_B of the bootstrapped conditional flow-matching loss (reference: 1)
    :param dcfm_lambda: weight lambda_D of the distributional conditional flow-matching loss (reference: 1)
    :param confidence_weight_temp: temperature c of the confidence weight ``sigmoid(-c / sigma) + 0.5``
        (reference: 0.3)
    :param ret_agg: aggregation over the K target fields of the returns and velocities in BCFM and DCFM,
        "mean" or "min"
    :param q_agg: aggregation over the K fields of the Q readouts (acting, the actor's Q term) and of the flows'
        standard deviations in the confidence weight, "mean" or "min"
    :param n_critics: number K of return vector fields (reference: 2)
    :param num_samples: number N of BC-flow samples scored by rejection sampling (reference: 16)
    :param flow_steps: number M of Euler steps of the BC flow and of the return flows (reference: 10)
    :param clip_flow_actions: clip the BC flow's actions after every Euler step (reference: True)
    :param clip_flow_returns: clip the returns to ``[R_min, R_max]`` (reference: True)
    :param min_reward: the smallest reward; ``R_min = min_reward / (1 - gamma)``. ``None`` takes the minimum over
        the training data's transitions at the first ``learn`` (as the reference), kept afterwards (online too)
    :param max_reward: the largest reward, likewise (``R_max``)
    :param normalize_q_loss: multiply the Q term by ``stopgrad(1 / mean|q|)`` (reference: False)
    :param policy_extraction: how the policy acts: "auto" (rejection sampling offline, the one-step policy
        online, as the reference's main loop), "rs" (rejection sampling) or "rpg" (the one-step policy)
    :param learning_rate: Adam learning rate (one Adam over all networks)
    :param batch_size: minibatch size
    :param gamma: discount factor (below 1 when ``clip_flow_returns``: the bounds divide by ``1 - gamma``)
    :param tau: Polyak coefficient of the target fields
    :param frame_stack: frames stacked for image observations (reference: 3)
    :param p_aug: probability of the random-crop augmentation per batch (reference: 0.5 for pixels)
    :param buffer_size: size of the online replay buffer (online fine-tuning)
    :param learning_starts: online steps collected before online training starts
    :param train_freq: online: update the model every ``train_freq`` steps
    :param gradient_steps: online: gradient steps per update
    :param action_noise: online: SB3 action noise added when acting
    :param success_timing: OGBench success timing used to relabel the dataset ("post" matches the papers)
    :param confounder: a confounder applied to the offline observations (``docs/datasets.md``)
    :param storage_device: where the offline frames live ("cpu" or "cuda")
    :param check_finite: stop with ``NonFiniteLossError`` when a loss becomes NaN/inf
    :param torch_compile: "auto" (default): compile the updates of a long ``learn`` call when a C++ compiler is
        present, eager otherwise (see :class:`~sb3_cfql.common.offline_algorithm.OfflineAlgorithm`); ``True``,
        ``False`` or a dict of ``torch.compile`` arguments. The Euler loops and the forward-mode Jacobian
        compile into one graph; the first compiled update takes minutes on a CPU
    :param precision: "fp32" (default) or "bf16" (autocast for the matmuls); "auto" is fp32 for this algorithm
        (its bf16 learning has not been measured against fp32)
    :param policy_kwargs: keyword arguments of the policy (``net_arch``, ``features_extractor_class``, ...)
    :param stats_window_size: window size for the rollout logging (online)
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param verbose: verbosity level: 0 no output, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, ...) on which the code should be run ("auto" uses CUDA when present)
    :param _init_setup_model: whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[Dict[str, Type[BasePolicy]]] = POLICY_ALIASES
    Inputs: ClassVar[Type[Any]] = ValueFlowsInputs
    policy: ValueFlowsPolicy
    val_loss_keys: ClassVar[Tuple[str, ...]] = (
        "critic_loss",
        "bcfm_loss",
        "dcfm_loss",
        "bc_flow_loss",
        "distill_loss",
        "q",
        "total_loss",
    )

    def __init__(
        self,
        policy: Union[str, Type[ValueFlowsPolicy]],
        env: Union[GymEnv, str],
        dataset: Any = None,
        val_dataset: Any = None,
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
        check_arguments(type(self), locals())  # also: gamma < 1 with clip_flow_returns, min_reward <= max_reward
        super().__init__(**self.base_arguments(locals()))
        self.alpha = float(alpha)
        self.bcfm_lambda = float(bcfm_lambda)
        self.dcfm_lambda = float(dcfm_lambda)
        self.confidence_weight_temp = float(confidence_weight_temp)
        self.ret_agg = ret_agg
        self.q_agg = q_agg
        self.n_critics = n_critics
        self.num_samples = num_samples
        self.flow_steps = flow_steps
        self.clip_flow_actions = clip_flow_actions
        self.clip_flow_returns = clip_flow_returns
        self.min_reward = None if min_reward is None else float(min_reward)
        self.max_reward = None if max_reward is None else float(max_reward)
        self.normalize_q_loss = normalize_q_loss
        self.policy_extraction = policy_extraction
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------------------------- set-up
    def _policy_build_kwargs(self) -> Dict[str, Any]:
        return dict(
            n_critics=self.n_critics,
            num_samples=self.num_samples,
            flow_steps=self.flow_steps,
            q_agg=self.q_agg,
            clip_flow_actions=self.clip_flow_actions,
            clip_flow_returns=self.clip_flow_returns,
        )

    def _setup_model(self) -> None:
        super()._setup_model()
        self._set_return_bounds()
        self.policy.extraction = self.acting_extraction()

    def _setup_offline_data(self) -> None:
        super()._setup_offline_data()
        if self.min_reward is None or self.max_reward is None:
            low, high = self.dataset_reward_range()
            self.min_reward = low if self.min_reward is None else self.min_reward
            self.max_reward = high if self.max_reward is None else self.max_reward
        self._set_return_bounds()

    def dataset_reward_range(self) -> Tuple[float, float]:
        """``(min r, max r)`` over the training data's transitions (the rows the buffer samples), as the reference
        takes them from its training dataset."""
        buffer = self.offline_buffer
        rewards = np.asarray(buffer.dataset.rewards, dtype=np.float64).reshape(-1)[buffer.valid_indices]
        return float(rewards.min()), float(rewards.max())

    def return_range(self) -> Tuple[float, float]:
        """``[R_min, R_max] = [min_reward, max_reward] / (1 - gamma)`` (unbounded while the rewards are unknown)."""
        if self.min_reward is None or self.max_reward is None or self.gamma >= 1.0:
            return -float("inf"), float("inf")
        return self.min_reward / (1.0 - self.gamma), self.max_reward / (1.0 - self.gamma)

    def _set_return_bounds(self) -> None:
        if self.min_reward is not None and self.max_reward is not None:
            self.policy.set_return_bounds(*self.return_range())

    def acting_extraction(self) -> str:
        """The policy extraction ``predict`` uses now: "rs" or "rpg" (``policy_extraction``; "auto" is "rs" offline
        and "rpg" once an online phase has begun)."""
        if self.policy_extraction != "auto":
            return self.policy_extraction
        return "rpg" if self.online_objective is not None else "rs"

    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        """SB3's ``_setup_learn`` (offline ``learn`` and ``learn_online``); the policy then acts with the phase's
        extraction, also when used (or saved) on its own."""
        result = super()._setup_learn(*args, **kwargs)
        self.policy.extraction = self.acting_extraction()
        return result

    def predict(
        self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
    ) -> Any:
        """SB3's ``predict`` with the policy extraction of :meth:`acting_extraction`."""
        self.policy.extraction = self.acting_extraction()
        return super().predict(observation, state, episode_start, deterministic)

    def export(
        self,
        path: Union[str, pathlib.Path],
        format: Optional[str] = None,
        noise: str = "input",
        opset: int = 18,
        verify: bool = True,
    ) -> str:
        """Export the acting policy (see :meth:`OfflineAlgorithm.export`). With rejection sampling the file is the
        ``deterministic=True`` policy (the fixed candidate noises are inside the graph, there is no noise input);
        with the one-step policy it takes the noise as the base's flow policies do."""
        self.policy.extraction = self.acting_extraction()
        return super().export(path, format=format, noise=noise, opset=opset, verify=verify)

    # -------------------------------------------------------------------------------------- losses
    def draw_noises(self, actions: th.Tensor, generator: Optional[th.Generator] = None) -> Dict[str, th.Tensor]:
        """The random numbers of one update (:class:`ValueFlowsInputs`), drawn in a fixed order: the rejection-sampling
        noises of the next actions (candidates and readout), the JVP's ``eps'``, the return flows' ``eps`` and times
        ``t``, the logged Q readout's noise; the BC flow's ``x0`` and ``t``, the one-step policy's noise and its Q
        readout's noise (``generator``: validation's own; default torch's global generator)."""
        batch, act = actions.shape
        n = self.num_samples
        return dict(
            next_actions=normal((batch, n, act), actions, generator),
            next_q=normal((batch, n, 1), actions, generator),
            jvp=normal((batch, 1), actions, generator),
            returns=normal((batch, 1), actions, generator),
            times=uniform((batch, 1), actions, generator),
            q=normal((batch, 1), actions, generator),
            x0=normal((batch, act), actions, generator),
            t=uniform((batch, 1), actions, generator),
            actor=normal((batch, act), actions, generator),
            actor_q=normal((batch, 1), actions, generator),
        )

    def confidence_weight(self, jac: th.Tensor) -> Tuple[th.Tensor, th.Tensor]:
        """``sigma_k = |d Phibar_k(eps'; s, a; 1) / d eps'|``, ``sigma = q_agg_k sigma_k`` and
        ``w = stopgrad(sigmoid(-c / sigma) + 0.5)`` in (0.5, 1): a wider return distribution gets more weight.

        :param jac: ``d Phibar_k / d eps'``, ``(K, B)`` (:meth:`ValueFlowsPolicy.flow_returns` with ``with_jvp``)
        :return: ``w`` and ``sigma``, ``(B,)`` each
        """
        sigma = aggregate(jac.abs(), self.q_agg)
        weight = th.sigmoid(-self.confidence_weight_temp / sigma) + 0.5
        return weight.detach(), sigma.detach()

    def bootstrap(self, batch: ReplayBufferSamples, next_value: th.Tensor) -> th.Tensor:
        """``r + gamma * m * z``, ``(B,)``, for a next-state value ``z`` (``(B,)``)."""
        masks = 1.0 - batch.dones.squeeze(-1)
        return batch.rewards.squeeze(-1) + self.discount(batch) * masks * next_value

    def bootstrapped_returns(self, batch: ReplayBufferSamples, next_returns: th.Tensor) -> th.Tensor:
        """``y = r + gamma * m * ret_agg_k Z_k``, ``(B,)``, for next-state returns ``Z_k`` (``(K, B)``)."""
        return self.bootstrap(batch, aggregate(next_returns, self.ret_agg))

    def bcfm_loss(
        self, critic_features: th.Tensor, actions: th.Tensor, returns: th.Tensor, noise: th.Tensor, times: th.Tensor
    ) -> th.Tensor:
        """Bootstrapped conditional flow matching: ``y`` the bootstrapped return, ``z_t = t y + (1 - t) eps``:
        ``L_B = sum_k (v_k(z_t, t | s, a) - (y - eps))^2``, per sample ``(B,)``.

        :param critic_features: the online fields' ``enc(s)``
        :param actions: the dataset's actions ``a``
        :param returns: ``y = r + gamma * m * ret_agg_k Phibar_k(eps; s', a'; 1)``, ``(B,)``
        :param noise: ``eps``, ``(B, 1)``
        :param times: ``t``, ``(B, 1)``
        """
        y = returns.unsqueeze(-1)
        noisy = times * y + (1.0 - times) * noise
        fields = self.policy.critic.forward_features(critic_features, noisy, times, actions).float()  # (K, B)
        return ((fields - (y - noise).squeeze(-1)) ** 2).sum(dim=0)

    def dcfm_loss(
        self,
        critic_features: th.Tensor,
        actions: th.Tensor,
        noisy_returns: th.Tensor,
        times: th.Tensor,
        target_velocity: th.Tensor,
    ) -> th.Tensor:
        """Distributional conditional flow matching: with ``z'_t = ret_agg_k Phibar_k(eps; s', a'; t)``,
        ``z_t = r + gamma * m * z'_t`` and ``u = ret_agg_k vbar_k(z'_t, t | s', a')`` (no ``gamma`` on ``u``):
        ``L_D = sum_k (v_k(z_t, t | s, a) - u)^2``, per sample ``(B,)``.

        :param critic_features: the online fields' ``enc(s)``
        :param actions: the dataset's actions ``a``
        :param noisy_returns: ``z_t``, ``(B,)``
        :param times: ``t``, ``(B, 1)``
        :param target_velocity: ``u``, ``(B,)``
        """
        fields = self.policy.critic.forward_features(
            critic_features, noisy_returns.unsqueeze(-1), times, actions
        ).float()
        return ((fields - target_velocity.unsqueeze(0)) ** 2).sum(dim=0)

    def critic_loss(
        self, features: Dict[str, th.Tensor], batch: ReplayBufferSamples, noises: Dict[str, th.Tensor]
    ) -> Dict[str, th.Tensor]:
        """``L = mean_b w (lambda_B L_B + lambda_D L_D)``, with ``a' = pi_RS(s')`` (online networks, no gradient) and
        the target fields for ``w``, ``y``, ``z'_t`` and ``u``.

        :param features: ``enc(s)`` of the online networks (``critic`` is differentiated)
        :param batch: the minibatch
        :param noises: the update's random numbers (:meth:`draw_noises`)
        """
        policy = self.policy
        target = policy.critic_target
        noise, times = noises["returns"], noises["times"]
        with th.no_grad():
            next_features = policy.encode_all(batch.next_observations, policy.rs_nets)
            next_actions = policy.rs_actions_from_features(next_features, noises["next_actions"], noises["next_q"])
            target_obs_features = target.encode(batch.observations)
            target_next_features = target.encode(batch.next_observations)
            _, jac = policy.flow_returns(target, target_obs_features, batch.actions, noises["jvp"], with_jvp=True)
            weight, sigma = self.confidence_weight(jac)
            # Phibar_k(eps; s', a'; 1) and Phibar_k(eps; s', a'; t): one Euler pass over 2B rows (end times 1 and t).
            both = cast(
                th.Tensor,
                policy.flow_returns(
                    target,
                    th.cat([target_next_features, target_next_features]),
                    th.cat([next_actions, next_actions]),
                    th.cat([noise, noise]),
                    end_times=th.cat([th.ones_like(times), times]),
                ),
            )
            n = times.shape[0]
            returns = self.bootstrapped_returns(batch, both[:, :n])
            noisy_next = aggregate(both[:, n:], self.ret_agg)  # z'_t
            noisy_returns = self.bootstrap(batch, noisy_next)  # z_t = r + gamma m z'_t
            target_velocity = aggregate(
                target.forward_features(target_next_features, noisy_next.unsqueeze(-1), times, next_actions).float(),
                self.ret_agg,
            )
            qs = policy.q_readout(policy.critic, features["critic"], batch.actions, noises["q"])
        bcfm = self.bcfm_loss(features["critic"], batch.actions, returns, noise, times)
        dcfm = self.dcfm_loss(features["critic"], batch.actions, noisy_returns, times, target_velocity)
        loss = (weight * (self.bcfm_lambda * bcfm + self.dcfm_lambda * dcfm)).mean()
        q = aggregate(qs, self.q_agg)
        return dict(
            critic_loss=loss,
            bcfm_loss=bcfm.mean(),
            dcfm_loss=dcfm.mean(),
            weight=weight.mean(),
            q=q.mean(),
            q_max=q.max(),
            q_min=q.min(),
            q_std=sigma.mean(),
            q_std_max=sigma.max(),
            q_std_min=sigma.min(),
        )

    def bc_flow_loss(self, flow_features: th.Tensor, actions: th.Tensor, x0: th.Tensor, t: th.Tensor) -> th.Tensor:
        """BC flow matching: ``mean || v_beta(s, x_t, t) - (a - x0) ||^2`` at ``x_t = (1 - t) x0 + t a``."""
        return flow_matching_loss(partial(self.policy.flow.forward_features, flow_features), actions, x0, t)

    @staticmethod
    def distill_loss(actor_actions: th.Tensor, flow_actions: th.Tensor) -> th.Tensor:
        """``mean || clip(mu(s, z), -1, 1) - flow(s, z) ||^2``: the one-step policy, clipped (unlike FQL), against
        the BC flow's actions for the same noise."""
        return ((actor_actions - flow_actions) ** 2).mean()

    def q_loss(self, q: th.Tensor) -> th.Tensor:
        """``-mean(q)``, optionally scaled by ``stopgrad(1 / mean|q|)``."""
        loss = -q.mean()
        if self.normalize_q_loss:
            loss = loss / q.abs().mean().detach()
        return loss

    def actor_values(
        self,
        features: Dict[str, th.Tensor],
        policy_actions: th.Tensor,
        flow_actions: th.Tensor,
        noise: th.Tensor,
        causal_mask: Optional[th.Tensor] = None,
    ) -> Tuple[th.Tensor, Dict[str, th.Tensor]]:
        """The value ``q`` (B,) of the one-step policy's actions in its Q term: ``q_agg_k Q_k(s, a_pi)`` of the Q
        readout, the fields' parameters and encoder frozen (the policy gets ``dQ/da``); and extra logs.

        :param features: ``enc(s)`` of the networks
        :param policy_actions: ``a_pi = clip(mu(s, z), -1, 1)``
        :param flow_actions: the BC flow's actions for the same ``z`` (used by Causal Value Flows)
        :param noise: the readout's ``eps``, ``(B, 1)``
        :param causal_mask: Causal Value Flows' per-row objective mask (unused here)
        """
        qs = self.policy.q_readout(
            self.policy.critic, features["critic"].detach(), policy_actions, noise, detach_params=True
        )
        return aggregate(qs, self.q_agg), {}

    def actor_loss(
        self,
        features: Dict[str, th.Tensor],
        actions: th.Tensor,
        noises: Dict[str, th.Tensor],
        causal_mask: Optional[th.Tensor] = None,
    ) -> Dict[str, th.Tensor]:
        """``L_bc(v_beta) + alpha * L_distill - mean(q)``, with ``a_pi = clip(mu(s, z), -1, 1)`` and
        ``q = q_agg_k Q_k(s, a_pi)``.

        :param features: ``enc(s)`` of the networks
        :param actions: the dataset's actions
        :param noises: the update's random numbers (:meth:`draw_noises`)
        :param causal_mask: passed to :meth:`actor_values`
        """
        policy = self.policy
        bc_flow_loss = self.bc_flow_loss(features["flow"], actions, noises["x0"], noises["t"])
        z = noises["actor"]
        # The flow's encoder output is reused (detached) for the Euler steps of the distillation target.
        flow_actions = policy.flow_actions_from_features(features["flow"].detach(), z)
        policy_actions = policy.actor.forward_features(features["actor"], z).float().clamp(-1.0, 1.0)
        distill_loss = self.distill_loss(policy_actions, flow_actions)
        q, extra = self.actor_values(features, policy_actions, flow_actions, noises["actor_q"], causal_mask)
        q_loss = self.q_loss(q)
        out = dict(
            actor_loss=bc_flow_loss + self.alpha * distill_loss + q_loss,
            bc_flow_loss=bc_flow_loss,
            distill_loss=distill_loss,
            q_loss=q_loss,
            actor_q=q.mean(),
        )
        out.update(extra)
        return out

    def compute_losses(self, batch: ReplayBufferSamples, inputs: ValueFlowsInputs) -> Dict[str, th.Tensor]:
        """The critic and actor losses from the current (pre-update) parameters; their sum is differentiated.

        :param batch: the minibatch (actions in [-1, 1], ``dones = 1 - mask``)
        :param inputs: the update's random numbers (:class:`ValueFlowsInputs`, from ``update_inputs``)
        """
        noises = inputs._asdict()
        features = self.policy.encode_all(batch.observations)
        losses = self.critic_loss(features, batch, noises)
        losses.update(self.actor_loss(features, batch.actions, noises))
        losses["total_loss"] = losses["critic_loss"] + losses["actor_loss"]
        return losses
