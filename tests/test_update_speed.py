"""The update step's bookkeeping, done with fewer operations, computes what the plain version computes:
the Polyak average of the targets, the logged means, and the training mode after acting."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import polyak_update

from tests.test_losses import _BoxEnv, make_batch, make_model


pytestmark = pytest.mark.usefixtures("one_thread")  # small models: a second thread only adds contention

def test_polyak_update_of_all_targets_equals_sb3_polyak_update_bitwise():
    model = make_model()
    policy = model.policy
    with th.no_grad():
        for param in policy.critic.parameters():
            param.add_(th.randn_like(param))  # online and target differ
    expected = [p.clone() for p in policy.critic_target.parameters()]
    polyak_update([p.clone() for p in policy.critic.parameters()], expected, model.tau)
    model._polyak_targets()
    for got, want in zip(policy.critic_target.parameters(), expected):
        assert th.equal(got, want)


def test_logged_means_average_each_key_over_the_updates_that_computed_it():
    model = make_model()
    model.set_logger(configure(None, [""]))
    rows = [dict(a=1.0, b=10.0), dict(a=2.0), dict(a=3.0, b=30.0), dict(a=4.5)]
    for row in rows:
        model._accumulate_logs({k: th.tensor(v) for k, v in row.items()})
    model._record_logs()
    logged = model.logger.name_to_value
    assert np.isclose(logged["train/a"], np.mean([1.0, 2.0, 3.0, 4.5]))
    assert np.isclose(logged["train/b"], 20.0)  # two updates computed b
    assert model._log_count == 0 and not model._log_sums


def test_logged_mean_of_one_key_set_is_the_float32_running_sum():
    model = make_model()
    model.set_logger(configure(None, [""]))
    values = th.rand(50)
    running = values[0].clone()
    for value in values[1:]:
        running = running + value
    for value in values:
        model._accumulate_logs({"x": value})
    model._record_logs()
    assert model.logger.name_to_value["train/x"] == float(running) / 50


def test_training_mode_is_restored_after_acting():
    model = make_model()
    model.offline_buffer = type("Buffer", (), {"sample": staticmethod(lambda n: make_batch())})()
    model.set_logger(configure(None, [""]))
    model.predict(np.zeros(model.observation_space.shape, dtype=np.float32))  # SB3's predict switches to eval
    assert not model.policy.actor.training
    model.train(gradient_steps=1, batch_size=8)
    assert model.policy.training and model.policy.actor.training and model.policy.critic.training


class _PlainStep:
    """What the update did before the cached-list step: the optimizer's own ``zero_grad`` and ``step``."""

    def zero_grad(self, optimizer):
        optimizer.zero_grad(set_to_none=True)

    def step(self, optimizer):
        optimizer.step()


def _params_and_moments(model):
    optimizer = model.policy.optimizer
    out = [p.detach().clone() for p in model.policy.parameters()]
    for group in optimizer.param_groups:
        for p in group["params"]:
            out += [t.clone() for t in optimizer.state[p].values()]
    return out


@pytest.mark.parametrize("algo", ["CFQL", "ReBRAC"])
def test_cached_fused_adam_step_equals_adam_step_bitwise(algo):
    """The update's ``FusedAdamStep`` gives the parameters, moments and step counts of ``Adam.step`` bit for
    bit, also on ReBRAC's critic-only updates, where the actor has no gradient and Adam skips it."""
    import sb3_cfql

    cls = sb3_cfql.get_algo(algo)
    models = []
    for plain in (False, True):
        model = make_model(cls) if algo == "CFQL" else cls("MlpPolicy", _BoxEnv(), seed=0, policy_kwargs=dict(net_arch=[32, 32]))
        if plain:
            model.__dict__["_fused_adam_step"] = _PlainStep()
        models.append(model)
    for i in range(7):
        for model in models:
            th.manual_seed(i)  # the same noises for both
            model._update(make_batch(seed=i))
            model._n_updates += 1
    assert models[0]._optimizer_step._groups is not None  # the cached path ran
    fast, plain = (_params_and_moments(model) for model in models)
    assert len(fast) == len(plain) > 0
    for a, b in zip(fast, plain):
        assert th.equal(a, b)


def test_cached_fused_adam_step_follows_a_reloaded_optimizer_state_and_step_hooks():
    model = make_model()
    for i in range(3):
        model._update(make_batch(seed=i))
    optimizer = model.policy.optimizer
    optimizer.load_state_dict(optimizer.state_dict())  # new state tensors: the cached lists must follow them
    steps = [optimizer.state[p]["step"] for p in optimizer.param_groups[0]["params"]]
    model._update(make_batch(seed=3))
    assert all(float(step) == 4.0 for step in steps)
    calls = []
    handle = optimizer.register_step_pre_hook(lambda opt, args, kwargs: calls.append(1))
    model._update(make_batch(seed=4))  # a hook: the optimizer's own step runs it
    handle.remove()
    assert calls == [1]
    assert all(float(step) == 5.0 for step in steps)


def test_polyak_lists_are_rebuilt_for_a_replaced_target():
    model = make_model()
    policy = model.policy
    model._polyak_targets()
    import copy

    policy.critic_target = copy.deepcopy(policy.critic_target)  # a new module: the cached lists are stale
    with th.no_grad():
        for param in policy.critic.parameters():
            param.add_(1.0)
    expected = [p.clone() for p in policy.critic_target.parameters()]
    polyak_update(list(policy.critic.parameters()), expected, model.tau)
    model._polyak_targets()
    for got, want in zip(policy.critic_target.parameters(), expected):
        assert th.equal(got, want)
