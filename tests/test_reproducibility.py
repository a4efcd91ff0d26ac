"""Speed work must not change the numbers: seeded runs repeat exactly, and the fast paths (fused Adam,
the batched discriminator pass) follow the plain implementation over 200 updates."""

import torch as th

from tests.test_losses import B, make_batch, make_model


def loss_trace(n_updates=200, **kwargs):
    th.manual_seed(0)
    model = make_model(**kwargs)
    batches = [make_batch(seed=i) for i in range(8)]
    trace = []
    for i in range(n_updates):
        losses = model._update(batches[i % len(batches)])
        trace.append([float(losses[k]) for k in ("critic_loss", "bc_flow_loss", "distill_loss", "q_loss", "disc_loss")])
    return th.tensor(trace, dtype=th.float64)


def test_same_seed_gives_identical_losses_over_200_updates():
    assert th.equal(loss_trace(), loss_trace())


def test_fused_adam_follows_the_plain_adam_over_200_updates():
    fast = loss_trace()
    plain = loss_trace(policy_kwargs=dict(net_arch=[32, 32], optimizer_kwargs=dict(fused=False, foreach=False)))
    assert th.allclose(fast, plain, rtol=1e-4, atol=1e-5), (fast - plain).abs().max()


def test_batched_discriminator_pass_equals_two_separate_passes():
    model = make_model()
    batch = make_batch()
    feats = model.policy.discriminator.encode(batch.observations)
    flow_actions, actor_actions = th.rand(B, 2) * 2 - 1, th.randn(B, 2)
    pos, neg = model.discriminator_logits(feats, flow_actions, actor_actions)
    disc = model.policy.discriminator
    assert th.allclose(pos, disc.forward_features(feats, flow_actions).squeeze(-1), atol=1e-6)
    assert th.allclose(neg, disc.forward_features(feats, actor_actions).squeeze(-1), atol=1e-6)
