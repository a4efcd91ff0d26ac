"""Network pieces shared by every algorithm's policy, and the base policy class they build on.

Every network of an algorithm is an :class:`EncodedNet`: its own features extractor (for states SB3's
``FlattenExtractor``, which has no parameters; for pixels one IMPALA encoder per network, as the reference
agents do) followed by a head on ``[enc(s), *extra_inputs]``. The critic ensembles are
:class:`CriticEnsemble` (``K`` members as one batched matmul). :class:`OfflinePolicy` owns what every
policy shares: the per-network ``net_arch``, one encoder per network (or one shared), Polyak target
copies, and one Adam over all trainable parameters (the reference agents' single optimizer).

Actions live in [-1, 1] inside the networks; SB3's ``predict`` rescales them to the env's bounds
(``squash_output=True``). Image observations reach the encoders as SB3 lays them out: uint8,
channel-first, ``(B, 3 * k, H, W)`` for ``k`` stacked frames (oldest first). The IMPALA encoders divide by
255 themselves; any other extractor (e.g. SB3's ``NatureCNN``) gets SB3's usual ``/ 255``.
"""

from __future__ import annotations

import copy
import os
from typing import IO, Any, Dict, List, Optional, Sequence, Tuple, Type, TypeVar, Union, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn

from sb3_cfql.common.torch_layers import ImpalaCombinedExtractor, ImpalaEncoder

#: Extractors that divide uint8 images by 255 themselves (SB3 must not scale their input again).
SELF_SCALING_EXTRACTORS = (ImpalaEncoder, ImpalaCombinedExtractor)

#: Hidden widths of every network by default (the reference agents' 4 x 512).
DEFAULT_NET_ARCH = (512, 512, 512, 512)


ModuleT = TypeVar("ModuleT", bound=nn.Module)


class NonFiniteObservationError(ValueError):
    """``predict`` was given an observation holding NaN or inf (a ``ValueError``); the message names the positions."""


#: Positions named in a :class:`NonFiniteObservationError` message (the count of the others follows them).
MAX_POSITIONS_NAMED = 5


def check_finite_observation(observation: Any, where: str = "predict") -> None:
    """Raise :class:`NonFiniteObservationError` when a float observation (an array, a batch, or a dict of them)
    holds NaN or inf, naming each position (the index in the array as given, and the key of a dict) and value.
    Integer observations (uint8 frames) are always finite; anything that is not an array is left to SB3.

    :param observation: what ``predict`` was given
    :param where: who checks, for the message
    """
    if isinstance(observation, tuple):
        return  # SB3's predict explains ``(obs, info)`` tuples itself
    items = observation.items() if isinstance(observation, dict) else [(None, observation)]
    named: List[str] = []
    total = 0
    for key, value in items:
        if isinstance(value, th.Tensor):
            value = value.detach().cpu().numpy()
        try:
            array = np.asarray(value)
        except Exception:  # pragma: no cover - left to SB3's conversion and its message
            continue
        if array.dtype.kind not in "fc":
            continue
        finite = np.isfinite(array)
        if finite.all():
            continue
        bad = np.argwhere(~finite)
        total += len(bad)
        for index in bad[: max(0, MAX_POSITIONS_NAMED - len(named))]:
            position = tuple(int(i) for i in index)
            item = array[position]
            what = "NaN" if np.isnan(item) else ("inf" if np.real(item) > 0 else "-inf")
            where_in = "" if key is None else f"[{key!r}]"
            named.append(f"{what} at {where_in}[{', '.join(str(i) for i in position)}]")
    if total:
        more = f" and {total - len(named)} more" if total > len(named) else ""
        raise NonFiniteObservationError(
            f"{where}: the observation holds non-finite values: {', '.join(named)}{more}. Networks fed NaN or inf "
            "return NaN actions, so nothing is predicted; check the env and its wrappers (SB3's VecCheckNan finds the "
            "step). To act on such observations anyway, set policy.check_finite_observations = False "
            "(docs/deployment.md)."
        )


class EncodedNet(nn.Module):
    """An encoder followed by a head that takes ``[enc(s), *extra_inputs]``.

    :param encoder: the network's own features extractor
    :param head: the MLP (or ensemble) on ``[enc(s), *extra_inputs]``
    :param observation_space: the policy's observation space (for SB3's ``preprocess_obs``)
    :param normalize_images: divide images by 255 before the encoder; ignored (never scaled twice) for
        extractors in ``SELF_SCALING_EXTRACTORS``
    """

    def __init__(
        self,
        encoder: BaseFeaturesExtractor,
        head: nn.Module,
        observation_space: spaces.Space,
        normalize_images: bool = True,
    ):
        super().__init__()
        self.encoder = encoder
        self.head = head
        self.observation_space = observation_space
        self.normalize_images = bool(normalize_images) and not isinstance(encoder, SELF_SCALING_EXTRACTORS)

    def encode(self, obs: PyTorchObs) -> th.Tensor:
        """``enc(s)``: SB3's preprocessing (float cast, one-hot, optional ``/ 255``), then the encoder."""
        return self.encoder(preprocess_obs(obs, self.observation_space, normalize_images=self.normalize_images))

    def forward_features(self, features: th.Tensor, *inputs: th.Tensor, **kwargs: Any) -> th.Tensor:
        return self.head(th.cat([features, *inputs], dim=-1), **kwargs)

    def forward(self, obs: PyTorchObs, *inputs: th.Tensor, **kwargs: Any) -> th.Tensor:
        return self.forward_features(self.encode(obs), *inputs, **kwargs)


class CriticEnsemble(EncodedNet):
    """``Q_k(s, a)`` for all k at once; returns ``(K, B)``."""

    def forward_features(  # type: ignore[override]  # the critic's inputs are the actions
        self, features: th.Tensor, actions: th.Tensor, detach_params: bool = False
    ) -> th.Tensor:
        return self.head(th.cat([features, actions], dim=-1), detach_params=detach_params).squeeze(-1)


class ValueNet(EncodedNet):
    """``V(s)`` (a head with one output); returns ``(B,)``."""

    def forward_features(self, features: th.Tensor) -> th.Tensor:  # type: ignore[override]
        return self.head(features).squeeze(-1)


class OfflinePolicy(BasePolicy):
    """Base of every algorithm's policy: the networks named in ``net_names``, each with its own encoder.

    A subclass lists its networks in ``net_names`` (the keys ``net_arch`` may use), builds them in
    :meth:`_build_networks` with :meth:`make_encoder`, and names its Polyak target copies in
    ``target_names`` (made by :meth:`make_target`). Its constructor takes its own arguments, keeps them with
    :meth:`keep_arguments` (so that a policy saved on its own loads with them) and passes the encoder and
    optimizer arguments below on as ``**base_kwargs``. The optimizer is one Adam over every parameter that is
    not a target's (a shared encoder counted once), as the reference agents use one Adam.

    :param observation_space: observation space
    :param action_space: action space (Box)
    :param lr_schedule: learning-rate schedule
    :param net_arch: hidden widths, one list for every network or a dict keyed by network name
        (default 4 x 512 for each, as the reference)
    :param features_extractor_class: encoder class; one instance per network (and a Polyak copy for each
        target) unless ``share_features_extractor``
    :param features_extractor_kwargs: its keyword arguments
    :param share_features_extractor: one encoder for all networks (cheaper; the reference never does it)
    :param normalize_images: divide images by 255 before an encoder that does not do it itself
    :param optimizer_class: optimizer (reference: Adam, default betas/eps, no weight decay)
    :param optimizer_kwargs: its keyword arguments (Adam defaults to ``fused=True``: the same update in one
        kernel; pass ``fused=False`` or ``foreach=...`` to choose another implementation)
    """

    #: the networks of the policy, in construction order (keys of a ``net_arch`` dict)
    net_names: Sequence[str] = ()
    #: attributes holding Polyak target copies (excluded from the optimizer, no gradients)
    target_names: Sequence[str] = ()
    #: the algorithm's name in error messages
    algorithm_name: str = "this algorithm"
    #: the subclass's own constructor arguments (:meth:`keep_arguments`), saved with the policy
    kept_arguments: Tuple[str, ...] = ()

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: Optional[Union[List[int], Dict[str, List[int]]]] = None,
        features_extractor_class: Type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: Optional[Dict[str, Any]] = None,
        share_features_extractor: bool = False,
        normalize_images: bool = True,
        optimizer_class: Type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: Optional[Dict[str, Any]] = None,
    ):
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"{self.algorithm_name} needs a continuous (Box) action space, got {action_space}")
        super().__init__(
            observation_space,
            action_space,
            features_extractor_class,
            features_extractor_kwargs,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=True,
            normalize_images=normalize_images,
        )
        self.net_arch = net_arch
        self.arch = self.parse_net_arch(net_arch)
        self.share_features_extractor = share_features_extractor
        self.action_dim = int(action_space.shape[0])
        object.__setattr__(self, "_shared_encoder", None)

    def parse_net_arch(self, net_arch: Optional[Union[List[int], Dict[str, List[int]]]]) -> Dict[str, List[int]]:
        """Hidden widths per network name."""
        if net_arch is None:
            net_arch = list(DEFAULT_NET_ARCH)
        if isinstance(net_arch, dict):
            unknown = set(net_arch) - set(self.net_names)
            if unknown:
                raise ValueError(
                    f"net_arch has unknown keys {sorted(unknown)}; expected some of {tuple(self.net_names)}"
                )
            return {name: list(net_arch.get(name, DEFAULT_NET_ARCH)) for name in self.net_names}
        widths = list(net_arch)
        if not widths or not all(isinstance(w, int) and w > 0 for w in widths):
            raise ValueError(
                f"net_arch must be a non-empty list of positive ints (or a dict of them), got {net_arch!r}"
            )
        return {name: list(widths) for name in self.net_names}

    def make_encoder(self) -> BaseFeaturesExtractor:
        """A new encoder for one network (the shared one when ``share_features_extractor``)."""
        if not self.share_features_extractor:
            return self.make_features_extractor()
        if self._shared_encoder is None:
            # Not registered as a submodule of its own: it is reached through the networks that use it
            # (the state dict keeps the layout of earlier versions).
            object.__setattr__(self, "_shared_encoder", self.make_features_extractor())
        return cast(BaseFeaturesExtractor, self._shared_encoder)

    @staticmethod
    def make_target(module: ModuleT) -> ModuleT:
        """A Polyak target copy of ``module`` (with its encoder), without gradients."""
        target = copy.deepcopy(module)
        target.requires_grad_(False)
        return target

    def make_optimizer(self, lr_schedule: Schedule) -> None:
        """One optimizer over all trainable parameters (targets excluded; a shared tensor counted once)."""
        prefixes = tuple(f"{name}." for name in self.target_names)
        params = [p for name, p in self.named_parameters() if not name.startswith(prefixes)]
        unique = list({id(p): p for p in params}.values())
        optimizer_kwargs = dict(self.optimizer_kwargs)
        if self.optimizer_class is th.optim.Adam and not {"fused", "foreach"} & set(optimizer_kwargs):
            # The same Adam update in one fused kernel (measurably faster on CPU and CUDA).
            optimizer_kwargs["fused"] = True
        self.optimizer = self.optimizer_class(unique, lr=lr_schedule(1), **optimizer_kwargs)  # type: ignore[call-arg]

    def keep_arguments(self, **arguments: Any) -> None:
        """Keep a subclass's own constructor arguments as attributes of the same names (call it before this
        class's ``__init__``): they are saved with the policy and given back to the constructor when a policy
        saved on its own is loaded (``_get_constructor_parameters``).

        :param arguments: name -> value
        """
        for name, value in arguments.items():
            setattr(self, name, value)
        self.kept_arguments = self.kept_arguments + tuple(arguments)

    def _get_constructor_parameters(self) -> Dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            dict(
                net_arch=self.net_arch,
                features_extractor_class=self.features_extractor_class,
                features_extractor_kwargs=self.features_extractor_kwargs,
                share_features_extractor=self.share_features_extractor,
                lr_schedule=self._dummy_schedule,
                optimizer_class=self.optimizer_class,
                optimizer_kwargs=self.optimizer_kwargs,
            )
        )
        data.update({name: getattr(self, name) for name in self.kept_arguments})
        return data

    @staticmethod
    def _dummy_schedule(progress_remaining: float) -> float:
        return 0.0

    def set_training_mode(self, mode: bool) -> None:
        for name in self.net_names:
            module = getattr(self, name, None)
            if module is not None:
                module.train(mode)
        self.training = mode

    def forward(self, obs: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self._predict(obs, deterministic=deterministic)

    #: ``predict`` refuses an observation holding NaN or inf with :class:`NonFiniteObservationError` naming the
    #: positions (``docs/deployment.md``, "Non-finite observations"). Set it to False on an instance
    #: (``model.policy.check_finite_observations = False``) to act on such observations anyway; it is not saved.
    check_finite_observations: bool = True

    def predict(
        self,
        observation: Union[np.ndarray, Dict[str, np.ndarray]],
        state: Optional[Any] = None,
        episode_start: Optional[np.ndarray] = None,
        deterministic: bool = False,
    ) -> Any:
        """SB3's ``predict``, after checking that the observation is finite (see ``check_finite_observations``)."""
        if self.check_finite_observations:
            check_finite_observation(observation, f"{type(self).__name__}.predict")
        return super().predict(observation, state, episode_start, deterministic)

    def save(self, path: Union[str, os.PathLike, IO[bytes]]) -> None:
        """SB3's policy file (the state dict and the constructor arguments: everything that decides how the
        policy acts), written atomically, with a checksum manifest that names the policy class
        (``sb3_cfql.common.save_util.save_policy_file``; ``docs/datasets.md``, "Checks at the boundary").

        :param path: the file (no suffix is added, as in SB3), or a writable binary file object
        """
        from sb3_cfql.common.save_util import save_policy_file

        save_policy_file(self, path)

    @classmethod
    def load(cls, path: Union[str, os.PathLike, IO[bytes]], device: Union[th.device, str] = "auto") -> OfflinePolicy:
        """Load a policy saved by :meth:`save`, after checking the file: missing, truncated, a member whose bytes
        changed, a model zip instead of a policy file, or a policy of another class raise ``SavedFileError``
        naming the file and the member (``sb3_cfql.common.save_util.load_policy_file``).

        :param path: the file, or a binary file object
        :param device: where the policy goes
        :return: the policy
        """
        from sb3_cfql.common.save_util import load_policy_file

        return load_policy_file(cls, path, device)

    def acting_module(self) -> nn.Module:
        """The network that acts, as a module ``(obs[, noise]) -> action in [-1, 1]`` (for export);
        its attribute ``takes_noise`` says whether it takes a noise input."""
        raise NotImplementedError(f"{type(self).__name__} does not define its acting module")


class ActingModule(nn.Module):
    """``(obs[, noise]) -> action in [-1, 1]``: the acting path of a policy as one module (for export).

    :param fn: the policy's acting function of ``(obs, noise)`` (or ``(obs,)`` when ``takes_noise`` is False)
    :param modules: the networks ``fn`` uses (registered so that ``.to``/export see their parameters)
    :param takes_noise: whether the action depends on a noise input ``z`` of the action's dimension
    :param action_dim: the action dimension
    """

    def __init__(self, fn: Any, modules: Dict[str, nn.Module], takes_noise: bool, action_dim: int):
        super().__init__()
        self.fn = fn
        self.nets = nn.ModuleDict(modules)
        self.takes_noise = takes_noise
        self.action_dim = action_dim

    def forward(self, obs: PyTorchObs, noise: Optional[th.Tensor] = None) -> th.Tensor:
        return self.fn(obs, noise) if self.takes_noise else self.fn(obs)


def policy_aliases(base: Type[OfflinePolicy]) -> Dict[str, Type[BasePolicy]]:
    """SB3's three policy names for an algorithm's policy class, as its ``policy_aliases``:

    - ``"MlpPolicy"``: ``base`` itself (state observations, flattened);
    - ``"CnnPolicy"``: ``base`` with one IMPALA-small encoder per network (uint8 channel-first frame stacks;
      ``features_extractor_kwargs=dict(features_dim=...)`` sizes its dense layer, 512 by default), as the
      reference agents encode pixels;
    - ``"MultiInputPolicy"``: ``base`` for ``Dict`` observations, an IMPALA encoder per image key and the vector
      keys flattened, per network.

    The two subclasses only change the default ``features_extractor_class`` and take ``base``'s arguments. They
    are named ``CnnPolicy`` and ``MultiInputPolicy`` in ``base``'s module (bind them there under those names, so
    that saved models find them).
    """

    def variant(name: str, extractor: Type[BaseFeaturesExtractor], what: str) -> Type[OfflinePolicy]:
        def __init__(
            self: Any, observation_space: spaces.Space, action_space: spaces.Box, lr_schedule: Schedule, **kwargs: Any
        ) -> None:
            kwargs.setdefault("features_extractor_class", extractor)
            base.__init__(self, observation_space, action_space, lr_schedule, **kwargs)

        doc = f"{base.__name__} for {what}. Takes the arguments of :class:`{base.__module__}.{base.__name__}`."
        cls = type(name, (base,), {"__init__": __init__, "__doc__": doc, "__module__": base.__module__})
        cls.__qualname__ = name
        return cls

    return {
        "MlpPolicy": base,
        "CnnPolicy": variant("CnnPolicy", ImpalaEncoder, "image observations: one IMPALA-small encoder per network"),
        "MultiInputPolicy": variant(
            "MultiInputPolicy",
            ImpalaCombinedExtractor,
            "``Dict`` observations: an IMPALA encoder per image key per network",
        ),
    }
