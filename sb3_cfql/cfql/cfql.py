"""Causal Flow Q-Learning (CFQL) and Flow Q-Learning (FQL) as a Stable-Baselines3 algorithm.

Each loss of one update is a short method that reads against ``spec/ALGORITHM.md`` (numbers in
brackets refer to its "Losses of one update" list). As in the reference code (and unlike SB3's
TD3/SAC), every loss of an update is computed from the same, pre-update parameters and one Adam step
is then applied to all networks [9b]; the target critic is Polyak-averaged with the *pre-update*
critic [9].
"""

from __future__ import annotations

import io
import math
import os
import pathlib
import time
import types
from typing import Any, Callable, ClassVar, Dict, Iterable, Optional, Tuple, Type, TypeVar, Union

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, ReplayBufferSamples, Schedule
from stable_baselines3.common.utils import polyak_update

from sb3_cfql.common.online import OnlineMixin
from sb3_cfql.cfql.policies import CFQLPolicy, CnnPolicy, MlpPolicy, MultiInputPolicy

SelfCFQL = TypeVar("SelfCFQL", bound="CFQL")

# Distillation weight alpha by task family (FQL reference README; the CFQL paper keeps FQL's defaults).
STATE_ALPHA = {"cube-single": 300.0, "cube-double": 300.0, "scene": 300.0, "puzzle-3x3": 1000.0, "puzzle-4x4": 1000.0}
PIXEL_ALPHA = {"cube-single": 300.0, "cube-double": 100.0, "scene": 100.0, "puzzle-3x3": 300.0, "puzzle-4x4": 300.0}
FALLBACK_ALPHA = 10.0  # the FQL agent's own default


PRECISIONS = ("fp32", "bf16")


def default_alpha(task_name: Optional[str]) -> float:
    """The reference distillation weight for an OGBench task name (``FALLBACK_ALPHA`` otherwise)."""
    if task_name:
        name = task_name.lower()
        table = PIXEL_ALPHA if name.startswith("visual-") else STATE_ALPHA
        for family, value in table.items():
            if family in name:
                return value
    return FALLBACK_ALPHA


def _own_code_copy(method: Callable[..., Any]) -> Callable[..., Any]:
    """The bound method with a private copy of its code object. ``torch.compile`` keeps its compiled
    graphs per code object, with a limit of 8 (``torch._dynamo.config.recompile_limit``): models that share
    ``compute_losses`` but differ in shapes, precision or hyperparameters would each add one, and past the
    limit every model falls back to eager mode. A copy per model gives each model its own cache."""
    func = method.__func__  # type: ignore[attr-defined]
    copy = types.FunctionType(func.__code__.replace(), func.__globals__, func.__name__, func.__defaults__, func.__closure__)
    copy.__kwdefaults__, copy.__qualname__, copy.__doc__ = func.__kwdefaults__, func.__qualname__, func.__doc__
    return types.MethodType(copy, method.__self__)  # type: ignore[attr-defined]


class NonFiniteLossError(FloatingPointError):
    """A loss became NaN or infinite; raised before the optimizer step so the parameters stay finite."""


class CFQL(OnlineMixin, OffPolicyAlgorithm):
    """
    Causal Flow Q-Learning (Li, Zhang & Bareinboim, ICML 2026), built on Flow Q-Learning (Park et al., 2025).

    ``learn`` trains offline from a dataset (one gradient step per timestep, no environment interaction).
    With ``causal=False`` (or the ``FQL`` class) it is exactly FQL.

    :param policy: the policy model ("MlpPolicy", "CnnPolicy", "MultiInputPolicy" or a class)
    :param env: the environment (used for its spaces, to find the matching OGBench dataset, and online)
    :param dataset: offline data: ``None`` finds the OGBench dataset matching the env's task in the OGBench
        folder; an OGBench dataset name; a path (``.npz``, ``.h5``); an ``OfflineDataset``; or a dict of arrays
    :param val_dataset: validation data in the same forms; ``None`` uses the ``-val`` file next to the
        dataset when it exists (train without validation otherwise)
    :param alpha: weight of the distillation term (not of the Q term); "auto" takes the reference value
        for the OGBench task family (300 for cube-single, ...), 10 for other envs
    :param n_critics: size K of the critic ensemble
    :param flow_steps: number M of Euler steps of the BC flow
    :param q_agg: aggregation of the target critic ensemble in the TD target, "mean" or "min"
    :param disc_coef: initial coefficient c of the discriminator loss (CFQL)
    :param disc_decay: decay the coefficient as ``c_t = max(1, c * exp(-2 * min(progress, 1)))``.
        Under Adam a constant factor on a loss whose parameters get no other gradient barely changes the
        update; the knob is kept because the paper sweeps it
    :param disc_decay_steps: number of offline steps over which ``progress`` runs from 0 to 1; ``None``
        takes the ``total_timesteps`` of the first ``learn`` call (kept when training continues)
    :param causal: CFQL (True) or FQL (False, no discriminator)
    :param normalize_q_loss: multiply the Q term by ``stopgrad(1 / mean|q|)``
    :param learning_rate: Adam learning rate (one Adam over all networks)
    :param batch_size: minibatch size
    :param gamma: discount factor
    :param tau: Polyak coefficient of the target critic
    :param frame_stack: number of frames stacked along channels for image observations (reference: 3);
        the offline buffer stacks by index and a plain image env is wrapped to stack the same way
    :param p_aug: probability of the random-crop augmentation per batch (reference: 0.5 for pixels)
    :param buffer_size: size of the online replay buffer (online fine-tuning)
    :param learning_starts: online steps collected before online training starts
    :param train_freq: online: update the model every ``train_freq`` steps
    :param gradient_steps: online: gradient steps per update
    :param success_timing: OGBench success timing used to relabel the dataset ("post" matches the papers)
    :param confounder: a confounder (name, e.g. "pixel-left", or object; see ``sb3_cfql.data.confounders``)
        applied in place to the offline observations; wrap the evaluation env with the same one
        (``sb3_cfql.make_env(..., confounder=...)``)
    :param storage_device: where the offline frames live ("cpu", or "cuda" to keep uint8 frames on the GPU)
    :param check_finite: stop with ``NonFiniteLossError`` when a loss becomes NaN/inf (one host sync per step)
    :param torch_compile: compile the loss computation (forward and backward) with ``torch.compile``
        (inductor): ``True`` for the defaults (``dynamic=False``), or a dict of ``torch.compile`` keyword
        arguments (e.g. ``dict(mode="reduce-overhead")`` on CUDA). Opt-in; the first update pays the
        compilation (20-60 s on CPU here, which needs a C++ compiler; inductor caches it on disk).
        The random numbers are drawn outside the compiled graph, so the losses follow the eager ones to
        float32 rounding (tested over 200 updates)
    :param precision: "fp32" (default) or "bf16": run the networks' matmuls and convolutions under
        ``torch.autocast`` in bfloat16 (parameters, Adam and the loss arithmetic stay float32). Opt-in;
        measured faster on CPUs with bf16 units, for wide networks or with ``torch_compile`` (README, "Speed")
    :param policy_kwargs: keyword arguments of the policy (``net_arch``, ``features_extractor_class``, ...)
    :param tensorboard_log: the log location for tensorboard (if None, no logging)
    :param verbose: verbosity level: 0 no output, 1 info, 2 debug
    :param seed: seed for the pseudo random generators
    :param device: device (cpu, cuda, ...) on which the code should be run ("auto" uses CUDA when present)
    :param _init_setup_model: whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[Dict[str, Type[BasePolicy]]] = {
        "MlpPolicy": MlpPolicy,
        "CnnPolicy": CnnPolicy,
        "MultiInputPolicy": MultiInputPolicy,
    }
    policy: CFQLPolicy

    def __init__(
        self,
        policy: Union[str, Type[CFQLPolicy]],
        env: Union[GymEnv, str],
        dataset: Any = None,
        val_dataset: Any = None,
        alpha: Union[float, str] = "auto",
        n_critics: int = 2,
        flow_steps: int = 10,
        q_agg: str = "mean",
        disc_coef: float = 1.0,
        disc_decay: bool = True,
        disc_decay_steps: Optional[int] = None,
        causal: bool = True,
        normalize_q_loss: bool = False,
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
        torch_compile: Union[bool, Dict[str, Any]] = False,
        precision: str = "fp32",
        policy_kwargs: Optional[Dict[str, Any]] = None,
        stats_window_size: int = 100,
        tensorboard_log: Optional[str] = None,
        verbose: int = 0,
        seed: Optional[int] = None,
        device: Union[th.device, str] = "auto",
        _init_setup_model: bool = True,
    ):
        if q_agg not in ("mean", "min"):
            raise ValueError(f"q_agg must be 'mean' or 'min', got {q_agg!r}")
        if flow_steps < 1:
            raise ValueError(f"flow_steps must be >= 1, got {flow_steps}")
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        if not isinstance(torch_compile, (bool, dict)):
            raise ValueError(f"torch_compile must be a bool or a dict of torch.compile arguments, got {torch_compile!r}")
        self.task_name = _env_task_name(env)
        env = _maybe_wrap_frame_stack(env, policy, frame_stack)
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            policy_kwargs=policy_kwargs,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
            support_multi_env=True,
        )
        self.dataset = dataset
        self.val_dataset = val_dataset
        self.alpha = float(default_alpha(self.task_name) if alpha == "auto" else alpha)
        self.n_critics = n_critics
        self.flow_steps = flow_steps
        self.q_agg = q_agg
        self.disc_coef = disc_coef
        self.disc_decay = disc_decay
        self.disc_decay_steps = disc_decay_steps
        self.causal = causal
        self.normalize_q_loss = normalize_q_loss
        self.success_timing = success_timing
        self.confounder = confounder
        self.storage_device = storage_device
        self.check_finite = check_finite
        self.torch_compile = torch_compile
        self.precision = precision
        self._compiled_losses: Optional[Callable[..., Dict[str, th.Tensor]]] = None
        # (CFQL.load builds the object without an env; the saved values then replace these.)
        space = getattr(self, "observation_space", None)
        image_obs = space is not None and _has_image_obs(space)
        self.frame_stack = int(frame_stack if frame_stack is not None else (3 if image_obs else 1))
        self.p_aug = float(p_aug if p_aug is not None else (0.5 if image_obs else 0.0))
        self.offline_steps = 0  # gradient steps taken on offline data (drives the disc_coef schedule)
        self.offline_buffer = None
        self.val_buffer = None
        self.online_objective: Optional[str] = None  # None while offline; see OnlineMixin
        self._log_sums: Dict[str, th.Tensor] = {}
        self._log_count = 0
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------------------------- set-up
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        # A private copy: the caller's dict must not learn our keys.
        self.policy_kwargs = dict(self.policy_kwargs, n_critics=self.n_critics, causal=self.causal)
        self.policy = self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs)
        self.policy = self.policy.to(self.device)
        self._convert_train_freq()
        # The online replay buffer is created when going online, never for offline training.
        self.replay_buffer = None

    def _excluded_save_params(self) -> list[str]:
        return super()._excluded_save_params() + [
            "dataset",
            "val_dataset",
            "offline_buffer",
            "val_buffer",
            "_log_sums",
            "_compiled_losses",
        ]

    def _get_torch_save_params(self) -> Tuple[list[str], list[str]]:
        # The optimizer (Adam moments) is saved too, so a loaded model trains on exactly.
        return ["policy", "policy.optimizer"], []

    def set_dataset(self, dataset: Any, val_dataset: Any = None) -> None:
        """Use this offline data for the next ``learn`` (e.g. after ``CFQL.load``, which keeps no data)."""
        self.dataset, self.val_dataset = dataset, val_dataset
        self.offline_buffer = self.val_buffer = None

    def _setup_offline_data(self) -> None:
        if self.offline_buffer is not None:
            return
        from sb3_cfql.data.resolve import make_offline_buffers

        self.offline_buffer, self.val_buffer = make_offline_buffers(
            self.dataset,
            self.val_dataset,
            task_name=self.task_name,
            observation_space=self.observation_space,
            action_space=self.action_space,
            device=self.device,
            frame_stack=self.frame_stack,
            success_timing=self.success_timing,
            storage_device=self.storage_device,
            confounder=self.confounder,
            verbose=self.verbose,
        )

    # -------------------------------------------------------------------------------------- losses
    def disc_coef_at(self, offline_step: int) -> float:
        """Discriminator coefficient ``c_t`` [8]."""
        if not self.disc_decay:
            return float(self.disc_coef)
        total = self.disc_decay_steps or 1
        progress = min(offline_step / total, 1.0)
        return max(1.0, self.disc_coef * math.exp(-2.0 * progress))

    def draw_noises(self, actions: th.Tensor) -> Dict[str, th.Tensor]:
        """The random numbers of one update, drawn in a fixed order: the noise of the next actions [1],
        the flow-matching source ``x0`` and times ``t`` [2], and the noise shared by the flow target and
        the one-step policy [3, 4]."""
        return dict(
            next=th.randn_like(actions),
            x0=th.randn_like(actions),
            t=th.rand(actions.shape[0], 1, device=actions.device, dtype=actions.dtype),
            actor=th.randn_like(actions),
        )

    def critic_loss(
        self, critic_features: th.Tensor, batch: ReplayBufferSamples, noise: Optional[th.Tensor] = None
    ) -> Tuple[th.Tensor, th.Tensor]:
        """TD loss of every ensemble member against ``r + gamma * m * agg_k Qtarget_k(s', a')`` [1]."""
        with th.no_grad():
            if noise is None:
                noise = th.randn_like(batch.actions)
            next_actions = self.policy.one_step_actions(batch.next_observations, noise)
            next_qs = self.policy.critic_target(batch.next_observations, next_actions).float()  # (K, B)
            next_q = next_qs.min(dim=0).values if self.q_agg == "min" else next_qs.mean(dim=0)
            masks = 1.0 - batch.dones.squeeze(-1)
            target = batch.rewards.squeeze(-1) + self.gamma * masks * next_q
        qs = self.policy.critic.forward_features(critic_features, batch.actions).float()  # (K, B)
        return ((qs - target.unsqueeze(0)) ** 2).mean(), qs

    def bc_flow_loss(
        self, flow_features: th.Tensor, actions: th.Tensor, x0: Optional[th.Tensor] = None, t: Optional[th.Tensor] = None
    ) -> th.Tensor:
        """Flow matching: regress ``v(s, x_t, t)`` on ``x1 - x0`` at ``x_t = (1 - t) x0 + t x1`` [2]."""
        if x0 is None:
            x0 = th.randn_like(actions)
        x1 = actions
        if t is None:
            t = th.rand(actions.shape[0], 1, device=actions.device, dtype=actions.dtype)
        x_t = (1.0 - t) * x0 + t * x1
        velocity = self.policy.flow.forward_features(flow_features, x_t, t).float()
        return ((velocity - (x1 - x0)) ** 2).mean()

    def distill_loss(self, actor_actions: th.Tensor, flow_actions: th.Tensor) -> th.Tensor:
        """One-step policy output (unclipped) against the clipped flow actions for the same noise [4]."""
        return ((actor_actions - flow_actions) ** 2).mean()

    def discriminator_logits(
        self, features: th.Tensor, flow_actions: th.Tensor, actor_actions: th.Tensor
    ) -> Tuple[th.Tensor, th.Tensor]:
        """Logits of ``D`` on the flow actions (positives) and on ``stopgrad(mu(s, z))`` (negatives) [5]."""
        disc = self.policy.discriminator
        assert disc is not None, "the discriminator exists only when causal=True"
        # Both sets in one forward pass of 2B rows (same parameters, larger matmuls, half the calls).
        n = flow_actions.shape[0]
        logits = disc.forward_features(
            th.cat([features, features]), th.cat([flow_actions, actor_actions.detach()])
        ).squeeze(-1).float()
        return logits[:n], logits[n:]

    @staticmethod
    def disc_loss(pos_logits: th.Tensor, neg_logits: th.Tensor) -> th.Tensor:
        """Binary cross-entropy on logits, flow actions labelled 1, one-step actions 0, averaged over both sets [5]."""
        logits = th.cat([pos_logits, neg_logits])
        labels = th.cat([th.ones_like(pos_logits), th.zeros_like(neg_logits)])
        return F.binary_cross_entropy_with_logits(logits, labels)

    @staticmethod
    def factual_weight(neg_logits: th.Tensor) -> th.Tensor:
        """``w = stopgrad(sigmoid(D(s, mu(s, z))))``: how much the policy's action looks like the data's [6]."""
        return th.sigmoid(neg_logits).detach()

    @staticmethod
    def causal_q(qs: th.Tensor, weight: th.Tensor) -> th.Tensor:
        """``w * mean_k Q_k + (1 - w) * min_k Q_k`` (the paper's approximate causal Q objective) [6]."""
        return weight * qs.mean(dim=0) + (1.0 - weight) * qs.min(dim=0).values

    def q_loss(self, q: th.Tensor) -> th.Tensor:
        """``-mean(q)``, optionally scaled by ``stopgrad(1 / mean|q|)`` [6]."""
        loss = -q.mean()
        if self.normalize_q_loss:
            loss = loss / q.abs().mean().detach()
        return loss

    def compute_losses(
        self,
        batch: ReplayBufferSamples,
        causal_mask: Optional[th.Tensor] = None,
        disc_coef: float = 1.0,
        noises: Optional[Dict[str, th.Tensor]] = None,
    ) -> Dict[str, th.Tensor]:
        """Every loss of one update from the current (pre-update) parameters [7].

        :param batch: the minibatch (actions in [-1, 1], ``dones = 1 - mask``)
        :param causal_mask: per-sample 1.0 where the CFQL objective applies (causal Q and discriminator
            loss), 0.0 where the FQL objective applies (plain ensemble mean); ``None`` means all samples
            follow ``self.causal``. Used by the balanced online mode.
        :param disc_coef: the coefficient ``c_t`` of the discriminator loss for this step
        :param noises: the update's random numbers (``draw_noises``); drawn here when ``None``
        """
        policy = self.policy
        if noises is None:
            noises = self.draw_noises(batch.actions)
        obs = batch.observations
        use_causal = self.causal and policy.discriminator is not None
        if causal_mask is not None and not use_causal:
            causal_mask = None

        if policy.share_features_extractor:
            shared = policy.critic.encode(obs)
            critic_features = flow_features = actor_features = disc_features = shared
        else:
            critic_features = policy.critic.encode(obs)
            flow_features = policy.flow.encode(obs)
            actor_features = policy.actor.encode(obs)
            disc_features = policy.discriminator.encode(obs) if use_causal else None

        critic_loss, _ = self.critic_loss(critic_features, batch, noises["next"])
        bc_flow_loss = self.bc_flow_loss(flow_features, batch.actions, noises["x0"], noises["t"])

        # [3, 4] Same noise for the flow target and the one-step policy; the flow encoder's output is
        # reused (detached) for the 10 Euler steps instead of encoding the observations again.
        noise = noises["actor"]
        flow_actions = policy.flow_actions_from_features(flow_features.detach(), noise, self.flow_steps)
        actor_actions = policy.actor.forward_features(actor_features, noise).float()
        distill_loss = self.distill_loss(actor_actions, flow_actions)

        # [6] The critic is frozen for the actor's Q term but stays in the graph so mu gets dQ/da.
        policy_actions = actor_actions.clamp(-1.0, 1.0)
        qs = policy.critic.forward_features(critic_features.detach(), policy_actions, detach_params=True).float()
        mean_q = qs.mean(dim=0)
        losses: Dict[str, th.Tensor] = {}
        if use_causal:
            pos_logits, neg_logits = self.discriminator_logits(disc_features, flow_actions, actor_actions)
            weight = self.factual_weight(neg_logits)
            causal_q = self.causal_q(qs, weight)
            if causal_mask is None:
                q = causal_q
                disc_loss = self.disc_loss(pos_logits, neg_logits)
                losses["factual_weight"] = weight.mean()
            else:
                sel = causal_mask > 0.5
                q = th.where(sel, causal_q, mean_q)
                # Only the causal rows train the discriminator (an empty selection gives a zero loss).
                n_sel = sel.sum().clamp(min=1)
                logits = th.cat([pos_logits, neg_logits])
                labels = th.cat([th.ones_like(pos_logits), th.zeros_like(neg_logits)])
                bce = F.binary_cross_entropy_with_logits(logits, labels, reduction="none")
                disc_loss = (bce * th.cat([sel, sel]).to(bce.dtype)).sum() / (2 * n_sel)
                losses["factual_weight"] = (weight * sel).sum() / n_sel
            losses["disc_loss"] = disc_loss
            losses["disc_accuracy"] = 0.5 * ((pos_logits > 0).float().mean() + (neg_logits < 0).float().mean())
        else:
            q = mean_q
        q_loss = self.q_loss(q)

        total = critic_loss + bc_flow_loss + self.alpha * distill_loss + q_loss
        if use_causal:
            total = total + disc_coef * losses["disc_loss"]
        losses.update(
            critic_loss=critic_loss,
            bc_flow_loss=bc_flow_loss,
            distill_loss=distill_loss,
            q_loss=q_loss,
            actor_loss=bc_flow_loss + self.alpha * distill_loss + q_loss,
            q=q.mean(),
            total_loss=total,
        )
        return losses

    # -------------------------------------------------------------------------------------- update
    def _augment(self, batch: ReplayBufferSamples) -> ReplayBufferSamples:
        if self.p_aug <= 0.0 or not _has_image_obs(self.observation_space):
            return batch
        from sb3_cfql.common.augment import maybe_augment

        obs, next_obs = maybe_augment(batch.observations, batch.next_observations, p_aug=self.p_aug)
        return batch._replace(observations=obs, next_observations=next_obs)

    def _update(self, batch: ReplayBufferSamples, causal_mask: Optional[th.Tensor] = None) -> Dict[str, th.Tensor]:
        """One joint step: all losses from the pre-update parameters, Polyak with the pre-update critic,
        then one Adam step [9, 9b]."""
        batch = self._augment(batch)
        disc_coef = self.disc_coef_at(self.offline_steps)
        losses = self._losses(batch, causal_mask=causal_mask, disc_coef=disc_coef)
        total = losses["total_loss"]
        if self.check_finite and not bool(th.isfinite(total)):
            bad = [k for k, v in losses.items() if not bool(th.isfinite(v).all())]
            raise NonFiniteLossError(
                f"non-finite loss at step {self.num_timesteps + 1} (update {self._n_updates + 1}): "
                f"{', '.join(bad)} = {', '.join(f'{float(losses[k].detach()):.4g}' for k in bad)}. "
                "Training stopped before the optimizer step; the parameters and saved checkpoints are unchanged."
            )
        optimizer = self.policy.optimizer
        optimizer.zero_grad(set_to_none=True)
        total.backward()
        # [9] Target update with the critic as it was before this step (one-step lag, as the reference).
        polyak_update(self.policy.critic.parameters(), self.policy.critic_target.parameters(), self.tau)
        optimizer.step()
        losses["disc_coef"] = th.tensor(disc_coef)
        return losses

    def _losses(
        self, batch: ReplayBufferSamples, causal_mask: Optional[th.Tensor] = None, disc_coef: float = 1.0
    ) -> Dict[str, th.Tensor]:
        """``compute_losses`` through the configured precision and compilation."""
        fn = self.compute_losses
        if self.torch_compile:
            if self._compiled_losses is None:
                options: Dict[str, Any] = dict(dynamic=False)
                if isinstance(self.torch_compile, dict):
                    options.update(self.torch_compile)
                self._compiled_losses = th.compile(_own_code_copy(self.compute_losses), **options)
            fn = self._compiled_losses
            # A tensor, not a Python float: a decaying coefficient must not trigger a recompilation per step.
            disc_coef = th.tensor(disc_coef, dtype=th.float32, device=self.device)  # type: ignore[assignment]
            if self.device.type == "cuda":
                # Under CUDA graphs (mode="reduce-overhead") each update is a new step whose replay may reuse
                # the previous outputs' memory; they are consumed (backward, logs) before the next update.
                th.compiler.cudagraph_mark_step_begin()
        # Drawn outside the (possibly compiled) graph, in eager order, so both modes see the same numbers.
        noises = self.draw_noises(batch.actions)
        if self.precision == "bf16":
            with th.autocast(device_type=self.device.type, dtype=th.bfloat16):
                return fn(batch, causal_mask=causal_mask, disc_coef=disc_coef, noises=noises)
        return fn(batch, causal_mask=causal_mask, disc_coef=disc_coef, noises=noises)

    def _accumulate_logs(self, losses: Dict[str, th.Tensor]) -> None:
        for key, value in losses.items():
            value = value.detach()
            self._log_sums[key] = self._log_sums[key] + value if key in self._log_sums else value.clone()
        self._log_count += 1

    def _record_logs(self) -> None:
        if self._log_count == 0:
            return
        for key, value in self._log_sums.items():
            self.logger.record(f"train/{key}", float(value) / self._log_count)
        self._log_sums, self._log_count = {}, 0
        self.logger.record("train/n_updates", self._n_updates)
        if self.val_buffer is not None:
            self.policy.set_training_mode(False)
            with th.no_grad():
                val_losses = self.compute_losses(
                    self.val_buffer.sample(self.batch_size), disc_coef=self.disc_coef_at(self.offline_steps)
                )
            for key in ("critic_loss", "bc_flow_loss", "distill_loss", "disc_loss", "q", "total_loss"):
                if key in val_losses:
                    self.logger.record(f"train/val_{key}", float(val_losses[key]))
            self.policy.set_training_mode(True)

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        """``gradient_steps`` updates on offline minibatches (online: see ``OnlineMixin.train_online``)."""
        if self.online_objective is not None:
            return self.train_online(gradient_steps, batch_size)
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        for _ in range(gradient_steps):
            batch = self.offline_buffer.sample(batch_size)
            losses = self._update(batch)
            self.offline_steps += 1
            self._n_updates += 1
            self._accumulate_logs(losses)

    # -------------------------------------------------------------------------------------- learn
    def learn(
        self: SelfCFQL,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1000,
        tb_log_name: str = "CFQL",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfCFQL:
        """Train offline: one gradient step per timestep, no environment interaction.

        :param total_timesteps: number of gradient steps (offline updates)
        :param callback: SB3 callback(s), called after every step (EvalCallback, CheckpointCallback, ...)
        :param log_interval: dump the logs (means over the interval, validation losses) every this many steps
        :param tb_log_name: name of the run for tensorboard
        :param reset_num_timesteps: whether to reset the step counter (``False`` continues a run, with the
            ``disc_coef`` schedule where it was)
        :param progress_bar: display a progress bar (tqdm and rich)
        """
        self._setup_offline_data()
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        if reset_num_timesteps:
            self.offline_steps = 0
        if self.disc_decay_steps is None:
            self.disc_decay_steps = total_timesteps - self.num_timesteps
        callback.on_training_start(locals(), globals())
        self._log_sums, self._log_count = {}, 0
        while self.num_timesteps < total_timesteps:
            self.train(gradient_steps=1, batch_size=self.batch_size)
            self.num_timesteps += 1
            self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
            callback.update_locals(locals())
            if not callback.on_step():
                break
            if log_interval > 0 and self.num_timesteps % log_interval == 0:
                self._dump_offline_logs()
        if self._log_count:
            self._dump_offline_logs()
        callback.on_training_end()
        return self

    def _dump_offline_logs(self) -> None:
        self._record_logs()
        elapsed = max(time.time_ns() - self.start_time, 1) / 1e9
        self.logger.record("time/updates_per_s", int((self.num_timesteps - self._num_timesteps_at_start) / elapsed))
        self.logger.record("time/time_elapsed", int(elapsed), exclude="tensorboard")
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(step=self.num_timesteps)

    # ------------------------------------------------------------------------------- save / load
    def save(
        self,
        path: Union[str, pathlib.Path, io.BufferedIOBase],
        exclude: Optional[Iterable[str]] = None,
        include: Optional[Iterable[str]] = None,
    ) -> None:
        """SB3's zip format, written atomically: a crash mid-save leaves the previous file intact."""
        if isinstance(path, (str, pathlib.Path)):
            path = pathlib.Path(path)
            if path.suffix == "":
                path = path.with_suffix(".zip")
            tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
            try:
                super().save(tmp, exclude=exclude, include=include)
                os.replace(tmp, path)
            finally:
                if tmp.exists():
                    tmp.unlink()
        else:
            super().save(path, exclude=exclude, include=include)


class FQL(CFQL):
    """Flow Q-Learning (Park et al., 2025): CFQL with the causal term off (no discriminator).

    Takes the same arguments as :class:`CFQL` (``causal`` is fixed to False).
    """

    def __init__(self, policy: Union[str, Type[CFQLPolicy]], env: Union[GymEnv, str], *args: Any, **kwargs: Any):
        kwargs["causal"] = False
        super().__init__(policy, env, *args, **kwargs)


def _has_image_obs(space: spaces.Space) -> bool:
    if isinstance(space, spaces.Dict):
        return any(is_image_space(s, check_channels=False) for s in space.spaces.values())
    return is_image_space(space, check_channels=False)


def _env_task_name(env: Any) -> Optional[str]:
    """The registered id of an env (or the env string), used to find its OGBench dataset and alpha."""
    if isinstance(env, str):
        return env
    try:
        from stable_baselines3.common.vec_env import VecEnv

        if isinstance(env, VecEnv):
            specs = env.get_attr("spec")
            return specs[0].id if specs and specs[0] is not None else None
        spec = getattr(env, "spec", None) or getattr(getattr(env, "unwrapped", None), "spec", None)
        return getattr(spec, "id", None)
    except Exception:  # pragma: no cover - exotic envs
        return None


def _maybe_wrap_frame_stack(env: Any, policy: Any, frame_stack: Optional[int]) -> Any:
    """Wrap a single env with raw RGB frames (H, W, 3), or a ``Dict`` env with such image keys, so that acting
    sees the same frame stacks as training (an env already stacked, e.g. by ``sb3_cfql.make_env``, is left alone)."""
    import gymnasium as gym

    if isinstance(env, str) or not isinstance(env, gym.Env):
        return env
    k = 3 if frame_stack is None else int(frame_stack)
    if k <= 1:
        return env
    from sb3_cfql.common.wrappers import FrameStackChannels

    space = env.observation_space
    if isinstance(space, spaces.Dict):
        raw_keys = [key for key, subspace in space.spaces.items() if _is_raw_rgb(subspace)]
        return FrameStackChannels(env, k, keys=raw_keys) if raw_keys else env
    return FrameStackChannels(env, k) if _is_raw_rgb(space) else env


def _is_raw_rgb(space: spaces.Space) -> bool:
    """A single channel-last RGB frame ``(H, W, 3)`` (not yet stacked)."""
    return isinstance(space, spaces.Box) and len(space.shape) == 3 and space.shape[-1] == 3 and is_image_space(space)
