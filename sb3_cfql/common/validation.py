"""Checks of constructor arguments: one rule per argument, shared by every algorithm (``docs/algorithms.md``,
"Arguments").

Each algorithm's constructor calls :func:`check_arguments` with its ``locals()``: every argument with an entry in
:data:`ARGUMENT_RULES` is checked by that entry, whichever algorithm takes it; then the rules between arguments
(:func:`check_argument_relations`) and the policy class (:func:`check_policy_class`). Each failure is a
:class:`HyperparameterError` (a ``ValueError``) naming the algorithm, the argument, the value and what is valid.
"""

from __future__ import annotations

import inspect
import math
import numbers
import os
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Tuple, Union

from sb3_cfql.common.catalogue import package_algorithms
from sb3_cfql.data.errors import UserInputError


class HyperparameterError(UserInputError):
    """An algorithm's argument is outside its valid range (a ``ValueError``)."""


def _fmt(value: Any) -> str:
    return repr(value)


def check_number(
    algo: str,
    name: str,
    value: Any,
    low: Optional[float] = None,
    high: Optional[float] = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    integer: bool = False,
    allow_none: bool = False,
) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is a finite number in the range (an int if ``integer``).

    :param algo: the algorithm's name (for the message)
    :param name: the argument's name
    :param value: its value
    :param low: lower bound (``None``: unbounded)
    :param high: upper bound (``None``: unbounded)
    :param low_inclusive: whether ``low`` itself is valid
    :param high_inclusive: whether ``high`` itself is valid
    :param integer: the value must be an integer
    :param allow_none: ``None`` is valid
    """
    if value is None and allow_none:
        return
    lo = "(-inf" if low is None else ("[" if low_inclusive else "(") + f"{low:g}"
    hi = "inf)" if high is None else f"{high:g}" + ("]" if high_inclusive else ")")
    expected = ("an integer" if integer else "a number") + f" in {lo}, {hi}" + (" or None" if allow_none else "")
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok and integer:
        ok = isinstance(value, numbers.Integral) or float(value).is_integer()
    if ok:
        v = float(value)
        ok = math.isfinite(v)
        if ok and low is not None:
            ok = v >= low if low_inclusive else v > low
        if ok and high is not None:
            ok = v <= high if high_inclusive else v < high
    if not ok:
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {expected}")


def check_choice(algo: str, name: str, value: Any, choices: Iterable[Any]) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is one of ``choices``."""
    choices = tuple(choices)
    if value not in choices:
        raise HyperparameterError(
            f"{algo}: {name}={_fmt(value)} is invalid; expected one of {', '.join(map(repr, choices))}"
        )


def check_type(algo: str, name: str, value: Any, types: Any, expected: str) -> None:
    """Raise :class:`HyperparameterError` unless ``isinstance(value, types)``."""
    if not isinstance(value, types) or (isinstance(value, bool) and bool not in _as_tuple(types)):
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {expected}")


def check_learning_rate(algo: str, value: Any) -> None:
    """A positive finite number, or a schedule (a callable of the remaining progress)."""
    if callable(value):
        return
    check_number(algo, "learning_rate", value, low=0.0, low_inclusive=False)


def check(algo: str, name: str, value: Any, ok: Callable[[Any], bool], expected: str) -> None:
    """Raise :class:`HyperparameterError` unless ``ok(value)``."""
    if not ok(value):
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {expected}")


def _as_tuple(types: Any) -> tuple:
    return types if isinstance(types, tuple) else (types,)


def is_nonnegative_number(value: Any) -> bool:
    """A finite real number (not a bool) ``>= 0``."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0


# ----------------------------------------------------------------------------------------------------------
# One rule per argument, shared by every algorithm (docs/algorithms.md, "Arguments")
# ----------------------------------------------------------------------------------------------------------
AUTO = "auto"
AGGREGATIONS = ("mean", "min")
TRAIN_FREQ_UNITS = ("step", "episode")
SEED_MAX = 2**32 - 1  # numpy's seeds run from 0 to 2**32 - 1


class Rule:
    """The rule of one argument: ``rule(algo, name, value, default)`` raises :class:`HyperparameterError` naming
    the algorithm, the argument, the value and what is valid. ``default`` is the argument's default in the
    algorithm's signature (the numbers with an ``"auto"`` default also take ``"auto"``).

    :param ok: whether a value is valid (``ok(value, default)``)
    :param expected: what is valid, in words (``expected(default)``, or a fixed string)
    :param choices: the valid values, for a rule that is a list of names
    """

    def __init__(
        self, ok: Callable[[Any, Any], bool], expected: Union[str, Callable[[Any], str]], choices: Tuple[str, ...] = ()
    ):
        self.ok = ok
        self._expected = expected
        self.choices = choices

    def expected(self, default: Any = None) -> str:
        return self._expected(default) if callable(self._expected) else self._expected

    def __call__(self, algo: str, name: str, value: Any, default: Any = None) -> None:
        if not self.ok(value, default):
            raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {self.expected(default)}")


def _is_auto(value: Any) -> bool:
    return isinstance(value, str) and value == AUTO


def _in_range(
    value: Any, low: Optional[float], high: Optional[float], low_inclusive: bool, high_inclusive: bool, integer: bool
) -> bool:
    try:
        check_number("", "", value, low, high, low_inclusive, high_inclusive, integer)
    except HyperparameterError:
        return False
    return True


def number_rule(
    low: Optional[float] = None,
    high: Optional[float] = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    integer: bool = False,
    allow_none: bool = False,
) -> Rule:
    """A finite number (an integer if ``integer``) in the range, or None if ``allow_none`` (as :func:`check_number`)."""
    lo = "(-inf" if low is None else ("[" if low_inclusive else "(") + f"{low:g}"
    hi = "inf)" if high is None else f"{high:g}" + ("]" if high_inclusive else ")")
    expected = ("an integer" if integer else "a number") + f" in {lo}, {hi}" + (" or None" if allow_none else "")
    return Rule(
        lambda v, d: (allow_none and v is None) or _in_range(v, low, high, low_inclusive, high_inclusive, integer),
        expected,
    )


def weight_rule(strict: bool = False) -> Rule:
    """A finite number >= 0 (> 0 if ``strict``); also ``"auto"`` where the algorithm's default is ``"auto"`` (the
    value for the task family, e.g. ``alpha``)."""
    bound = ">" if strict else ">="

    def ok(value: Any, default: Any) -> bool:
        if _is_auto(value):
            return _is_auto(default)
        return _in_range(value, 0.0, None, not strict, True, False)

    return Rule(ok, lambda d: ("'auto' or " if _is_auto(d) else "") + f"a number {bound} 0 (finite)")


def choice_rule(*choices: str) -> Rule:
    """One of the given names."""
    return Rule(lambda v, d: isinstance(v, str) and v in choices, "one of " + ", ".join(map(repr, choices)), choices)


def bool_rule() -> Rule:
    """``True`` or ``False`` (not 0 or 1)."""
    return Rule(lambda v, d: isinstance(v, bool), "True or False")


def _is_train_freq(value: Any) -> bool:
    from stable_baselines3.common.type_aliases import TrainFreq

    if isinstance(value, TrainFreq):
        return True
    if isinstance(value, tuple):
        return len(value) == 2 and _in_range(value[0], 1, None, True, True, True) and value[1] in TRAIN_FREQ_UNITS
    return _in_range(value, 1, None, True, True, True)


def _is_device(value: Any) -> bool:
    import torch

    return isinstance(value, (str, torch.device))


def _is_action_noise(value: Any) -> bool:
    from stable_baselines3.common.noise import ActionNoise

    return value is None or isinstance(value, ActionNoise)


#: The rule of each argument, by name; every algorithm that takes the argument checks it with this rule. An
#: argument not listed (``policy``, ``env``, the data arguments) is checked where it is used.
ARGUMENT_RULES: Dict[str, Rule] = {
    # common arguments (OfflineAlgorithm)
    "learning_rate": Rule(
        lambda v, d: callable(v) or _in_range(v, 0.0, None, False, True, False),
        "a number in (0, inf) or a schedule (a callable of the remaining progress)",
    ),
    "batch_size": number_rule(low=1, integer=True),
    "gamma": number_rule(low=0.0, high=1.0),
    "tau": number_rule(low=0.0, high=1.0, low_inclusive=False),  # tau = 0: targets that never move
    "frame_stack": number_rule(low=1, integer=True, allow_none=True),
    "p_aug": number_rule(low=0.0, high=1.0, allow_none=True),
    "buffer_size": number_rule(low=1, integer=True),
    "learning_starts": number_rule(low=0, integer=True),
    "train_freq": Rule(
        lambda v, d: _is_train_freq(v), "an integer in [1, inf) or a tuple (n >= 1, 'step' or 'episode')"
    ),
    "gradient_steps": number_rule(low=-1, integer=True),  # -1: as many as env steps (SB3)
    "action_noise": Rule(lambda v, d: _is_action_noise(v), "an SB3 ActionNoise or None"),
    "success_timing": choice_rule("post", "pre"),
    "storage_device": Rule(lambda v, d: _is_device(v), "a device name ('cpu', 'cuda', ...) or a torch.device"),
    "check_finite": bool_rule(),
    "torch_compile": Rule(
        lambda v, d: isinstance(v, (bool, dict)) or _is_auto(v), "'auto', a bool or a dict of torch.compile arguments"
    ),
    "precision": choice_rule("auto", "fp32", "bf16"),
    "policy_kwargs": Rule(lambda v, d: v is None or isinstance(v, dict), "a dict or None"),
    "stats_window_size": number_rule(low=1, integer=True),
    "tensorboard_log": Rule(
        lambda v, d: v is None or isinstance(v, (str, os.PathLike)), "a folder (str or path) or None"
    ),
    "verbose": number_rule(low=0, integer=True),
    "seed": number_rule(low=0, high=SEED_MAX, integer=True, allow_none=True),
    "device": Rule(lambda v, d: _is_device(v), "'auto', a device name ('cpu', 'cuda', ...) or a torch.device"),
    # loss weights and coefficients
    "alpha": weight_rule(),
    "alpha_actor": weight_rule(),
    "alpha_critic": weight_rule(),
    "kappa": weight_rule(strict=True),
    "bcfm_lambda": weight_rule(),
    "dcfm_lambda": weight_rule(),
    "confidence_weight_temp": weight_rule(),
    "actor_noise": weight_rule(),
    "actor_noise_clip": weight_rule(),
    "expectile": number_rule(low=0.0, high=1.0, low_inclusive=False, high_inclusive=False),
    "disc_coef": weight_rule(),
    # sizes and counts
    "n_critics": number_rule(low=1, integer=True),
    "flow_steps": number_rule(low=1, integer=True),
    "num_samples": number_rule(low=1, integer=True),
    "num_quantiles": number_rule(low=1, integer=True),
    "num_cosines": number_rule(low=1, integer=True),
    "embedding_dim": number_rule(low=1, integer=True),
    "actor_freq": number_rule(low=1, integer=True),
    "disc_decay_steps": number_rule(low=1, integer=True, allow_none=True),
    "causal_return_steps": number_rule(low=1, integer=True, allow_none=True),
    "min_reward": number_rule(allow_none=True),
    "max_reward": number_rule(allow_none=True),
    # choices
    "q_agg": choice_rule(*AGGREGATIONS),
    "ret_agg": choice_rule(*AGGREGATIONS),
    "quantile_agg": choice_rule(*AGGREGATIONS),
    "actor_loss": choice_rule("awr", "ddpgbc"),
    "policy_extraction": choice_rule("auto", "rs", "rpg"),
    "causal_in": choice_rule("actor", "actor+acting"),
    # switches
    "causal": bool_rule(),
    "disc_decay": bool_rule(),
    "normalize_q_loss": bool_rule(),
    "clip_flow_actions": bool_rule(),
    "clip_flow_returns": bool_rule(),
    "critic_layer_norm": bool_rule(),
    "actor_layer_norm": bool_rule(),
}

#: ``gamma`` of an algorithm that clips its returns to ``[min_reward, max_reward] / (1 - gamma)``
CLIPPED_RETURNS_GAMMA = number_rule(low=0.0, high=1.0, high_inclusive=False)

#: Arguments that only act through the causal objective: with ``causal=False`` they must stay at their defaults.
CAUSAL_ONLY_ARGUMENTS = ("disc_coef", "disc_decay", "disc_decay_steps", "causal_in", "causal_return_steps")


def signature_defaults(owner: type) -> Dict[str, Any]:
    """The arguments of ``owner``'s constructor and their defaults (``inspect.Parameter.empty`` when required)."""
    return {
        name: p.default
        for name, p in inspect.signature(owner.__init__).parameters.items()  # type: ignore[misc]
        if name != "self" and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    }


def check_arguments(owner: type, arguments: Mapping[str, Any]) -> None:
    """Check a constructor's arguments, each by its rule in :data:`ARGUMENT_RULES`, then the rules between
    arguments (:func:`check_argument_relations`) and the policy class (:func:`check_policy_class`).

    :param owner: the algorithm class (its name is in the messages, its signature gives the defaults)
    :param arguments: the constructor's ``locals()`` (names without a rule are skipped)
    """
    algo = owner.__name__
    defaults = signature_defaults(owner)
    for name, value in arguments.items():
        rule = ARGUMENT_RULES.get(name)
        if rule is not None:
            rule(algo, name, value, defaults.get(name, inspect.Parameter.empty))
    check_argument_relations(algo, arguments, defaults)
    if "policy" in arguments:
        check_policy_class(owner, arguments["policy"])


def check_argument_relations(algo: str, arguments: Mapping[str, Any], defaults: Mapping[str, Any]) -> None:
    """The rules that tie arguments together (each argument already passed its own rule).

    - ``causal=False``: the arguments of the causal objective (:data:`CAUSAL_ONLY_ARGUMENTS`) must stay at their
      defaults; they would have no effect.
    - ``disc_decay=True`` needs ``disc_coef >= 1``: the schedule ``c_t = max(1, c * exp(-2 * progress))`` gives 1 at
      every step for any ``c <= 1``, so a smaller ``c`` would silently be 1 (``disc_decay=False`` keeps ``c``).
    - ``min_reward <= max_reward``.
    - ``clip_flow_returns=True`` needs ``gamma < 1``: the return bounds divide by ``1 - gamma``.
    - ``policy_kwargs`` must not repeat an argument of the algorithm (the algorithm's own value would win).
    """
    get = arguments.get
    if "causal" in arguments and get("causal") is False:
        for name in CAUSAL_ONLY_ARGUMENTS:
            if name in arguments and name in defaults and not _same(arguments[name], defaults[name]):
                raise HyperparameterError(
                    f"{algo}: {name}={_fmt(arguments[name])} has no effect with causal=False (no causal objective); "
                    f"leave it at its default {_fmt(defaults[name])} or set causal=True"
                )
    if get("disc_decay") is True and "disc_coef" in arguments and float(arguments["disc_coef"]) < 1.0:
        raise HyperparameterError(
            f"{algo}: disc_coef={_fmt(arguments['disc_coef'])} is invalid with disc_decay=True; expected a number >= 1: "
            "the decayed coefficient c_t = max(1, c * exp(-2 * progress)) is 1 at every step for c <= 1. "
            "Pass disc_decay=False for a constant coefficient below 1"
        )
    low, high = get("min_reward"), get("max_reward")
    if low is not None and high is not None and low > high:
        raise HyperparameterError(f"{algo}: min_reward={_fmt(low)} is larger than max_reward={_fmt(high)}")
    if get("clip_flow_returns") is True and "gamma" in arguments:
        CLIPPED_RETURNS_GAMMA(algo, "gamma", arguments["gamma"])
    repeated = sorted(set(get("policy_kwargs") or {}) & (set(defaults) - {"policy", "env", "policy_kwargs"}))
    if repeated:
        raise HyperparameterError(f"{algo}: pass {', '.join(repeated)} to {algo} itself, not in policy_kwargs")


def _same(value: Any, default: Any) -> bool:
    """``value == default`` for plain values (``1 == 1.0``; ``True`` is not ``1``)."""
    if value is default:
        return True
    if isinstance(value, bool) != isinstance(default, bool):
        return False
    try:
        return bool(value == default)
    except Exception:  # noqa: BLE001 - an array or an object without a plain ==
        return False


# ----------------------------------------------------------------------------------------------- policies
def policy_family(owner: type) -> Optional[type]:
    """The most specific class that every policy of ``owner.policy_aliases`` derives from (CFQL: ``CFQLPolicy``),
    or None for an algorithm without aliases."""
    classes = list(dict.fromkeys(getattr(owner, "policy_aliases", {}).values()))
    if not classes:
        return None
    for base in classes[0].__mro__:
        if all(issubclass(cls, base) for cls in classes):
            return base
    return None  # pragma: no cover - object is a common base


def check_policy_class(owner: type, policy: Any) -> None:
    """A policy given as a class must be one of ``owner``'s policies: a subclass of its policy family
    (:func:`policy_family`) and not of a more specific family of another registered algorithm (Causal Value
    Flows' policy is a Value Flows policy with a discriminator). Names (``"MlpPolicy"``) are resolved by SB3.

    :raises HyperparameterError: naming the class given and the classes expected
    """
    if isinstance(policy, str):
        return
    algo = owner.__name__
    family = policy_family(owner)
    if family is None:
        return
    aliases = getattr(owner, "policy_aliases", {})
    expected = ", ".join(f"{cls.__module__}.{cls.__qualname__}" for cls in dict.fromkeys(aliases.values()))
    hint = (
        f"; expected a name ({', '.join(map(repr, aliases))}: {algo}'s own policies), one of {algo}'s classes "
        f"({expected}) or a subclass of {family.__qualname__}"
    )
    if not isinstance(policy, type):
        raise HyperparameterError(f"{algo}: policy={_fmt(policy)} is invalid{hint}")
    name = f"{policy.__module__}.{policy.__qualname__}"
    if not issubclass(policy, family):
        raise HyperparameterError(f"{algo}: policy={name} is not a policy of {algo}{hint}")
    for other in package_algorithms():
        other_family = policy_family(other)
        more_specific = other_family is not None and other_family is not family and issubclass(other_family, family)
        if more_specific and other_family is not None and issubclass(policy, other_family):
            raise HyperparameterError(f"{algo}: policy={name} is {other.__name__}'s policy, not {algo}'s{hint}")
