"""A JAX reference for the throughput benchmark: the FQL and CFQL updates in JAX/flax/optax, timed on the
same shapes.

    pip install jax flax optax          # not dependencies of sb3_cfql; only this script needs them
    python -m benchmarks.jax_fql --nets 4x512 3x256 --algos fql cfql
    python -m benchmarks.throughput --nets 4x512 3x256 --algos fql cfql --jax --jax-python VENV/bin/python
        # ours and this script side by side in one run, alternating (one table with the ratios)
    python -m benchmarks.jax_fql --serve --nets 3x256 --algos fql   # that run's JAX side: windows on request

The update does the work of the public FQL agent, written the way that code is written (one ``jax.jit``
over the whole step): a 2-member critic ensemble (``nn.vmap`` over an MLP with LayerNorm), the BC flow
velocity field and the one-step policy (MLPs without LayerNorm), GELU (flax's default tanh approximation),
Xavier-uniform kernels; the TD loss with the one-step policy's next actions and the mean of the target
ensemble, the flow-matching loss, the 10-step Euler distillation target, ``alpha * distill`` and ``-Q``,
one Adam step over all parameters and the Polyak update of the target critic with the pre-update critic.
It also samples the one-step policy once more for the ``mse`` metric, as the public code does. Batches
are random (cube-single shapes: 28-dim observations, 5-dim actions, batch 256), so it measures speed only.

CFQL (``--algos cfql``) adds, in the same style, CFQL's terms (``docs/algorithms.md``, CFQL): a discriminator
``D(s, a)`` (an MLP with LayerNorm, one logit) evaluated once on the flow actions and the detached one-step
actions stacked (2B rows), its binary cross-entropy times the coefficient ``c_t``, and the actor's Q term on
``w * mean_k Q_k + (1 - w) * min_k Q_k`` with ``w = stopgrad(sigmoid(D(s, mu(s, z))))``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from functools import partial
from typing import Callable, List, Optional, Sequence, Tuple

OBS_DIM, ACT_DIM = 28, 5


def build(
    hidden: Sequence[int],
    batch_size: int,
    flow_steps: int = 10,
    alpha: float = 300.0,
    seed: int = 0,
    causal: bool = False,
    disc_coef: float = 1.0,
):
    """(update_fn, state, batches): a jitted ``state, batch -> state, info`` and its initial state
    (``causal``: the CFQL update, FQL's plus the discriminator's terms)."""
    import flax.linen as nn
    import jax
    import jax.numpy as jnp
    import numpy as np
    import optax

    init = nn.initializers.variance_scaling(1.0, "fan_avg", "uniform")

    class MLP(nn.Module):
        dims: Sequence[int]
        layer_norm: bool = False

        @nn.compact
        def __call__(self, x):
            for i, size in enumerate(self.dims):
                x = nn.Dense(size, kernel_init=init)(x)
                if i + 1 < len(self.dims):
                    x = nn.gelu(x)
                    if self.layer_norm:
                        x = nn.LayerNorm()(x)
            return x

    class Critic(nn.Module):
        @nn.compact
        def __call__(self, obs, actions):
            ens = nn.vmap(
                MLP, variable_axes={"params": 0}, split_rngs={"params": True}, in_axes=None, out_axes=0, axis_size=2
            )
            return ens((*hidden, 1), layer_norm=True)(jnp.concatenate([obs, actions], -1)).squeeze(-1)

    class Field(nn.Module):
        @nn.compact
        def __call__(self, obs, x, t=None):
            inputs = [obs, x] if t is None else [obs, x, t]
            return MLP((*hidden, ACT_DIM))(jnp.concatenate(inputs, -1))

    class Discriminator(nn.Module):
        @nn.compact
        def __call__(self, obs, actions):
            return MLP((*hidden, 1), layer_norm=True)(jnp.concatenate([obs, actions], -1)).squeeze(-1)

    critic, flow, actor, disc = Critic(), Field(), Field(), Discriminator()
    rng = jax.random.PRNGKey(seed)
    k1, k2, k3, k4, rng = jax.random.split(rng, 5)
    ex_o, ex_a = jnp.zeros((1, OBS_DIM)), jnp.zeros((1, ACT_DIM))
    params = dict(
        critic=critic.init(k1, ex_o, ex_a)["params"],
        flow=flow.init(k2, ex_o, ex_a, ex_a[:, :1])["params"],
        actor=actor.init(k3, ex_o, ex_a)["params"],
    )
    if causal:
        params["disc"] = disc.init(k4, ex_o, ex_a)["params"]
    target = jax.tree_util.tree_map(lambda x: x.copy(), params["critic"])  # the reference starts the target as a copy
    tx = optax.adam(3e-4)
    opt_state = tx.init(params)

    def flow_actions(p, obs, noise):
        x = noise
        for i in range(flow_steps):
            t = jnp.full((obs.shape[0], 1), i / flow_steps)
            x = x + flow.apply({"params": p["flow"]}, obs, x, t) / flow_steps
        return jnp.clip(x, -1, 1)

    def loss_fn(grad_p, p, target_p, batch, key):
        k_next, k_x, k_t, k_noise, k_mse = jax.random.split(key, 5)
        obs, act = batch["observations"], batch["actions"]
        b = act.shape[0]
        next_a = jnp.clip(
            actor.apply({"params": p["actor"]}, batch["next_observations"], jax.random.normal(k_next, (b, ACT_DIM))),
            -1,
            1,
        )
        next_q = critic.apply({"params": target_p}, batch["next_observations"], next_a).mean(0)
        target_q = batch["rewards"] + 0.99 * batch["masks"] * next_q
        q = critic.apply({"params": grad_p["critic"]}, obs, act)
        critic_loss = jnp.square(q - target_q).mean()

        x0 = jax.random.normal(k_x, (b, ACT_DIM))
        t = jax.random.uniform(k_t, (b, 1))
        pred = flow.apply({"params": grad_p["flow"]}, obs, (1 - t) * x0 + t * act, t)
        bc_flow_loss = jnp.mean((pred - (act - x0)) ** 2)
        noise = jax.random.normal(k_noise, (b, ACT_DIM))
        target_a = flow_actions(p, obs, noise)
        actor_a = actor.apply({"params": grad_p["actor"]}, obs, noise)
        distill_loss = jnp.mean((actor_a - target_a) ** 2)
        qs = critic.apply({"params": p["critic"]}, obs, jnp.clip(actor_a, -1, 1))
        info = {}
        if causal:
            # One discriminator pass over the flow actions (label 1) and the detached one-step actions (label 0).
            logits = disc.apply(
                {"params": grad_p["disc"]},
                jnp.concatenate([obs, obs]),
                jnp.concatenate([target_a, jax.lax.stop_gradient(actor_a)]),
            )
            labels = jnp.concatenate([jnp.ones(b), jnp.zeros(b)])
            disc_loss = optax.sigmoid_binary_cross_entropy(logits, labels).mean()
            w = jax.lax.stop_gradient(jax.nn.sigmoid(logits[b:]))
            q = w * qs.mean(0) + (1 - w) * qs.min(0)
            info = dict(disc_loss=disc_loss, factual_weight=w.mean())
        else:
            q = qs.mean(0)
        q_loss = -q.mean()
        mse_a = jnp.clip(actor.apply({"params": p["actor"]}, obs, jax.random.normal(k_mse, (b, ACT_DIM))), -1, 1)
        mse = jnp.mean((mse_a - act) ** 2)
        total = critic_loss + bc_flow_loss + alpha * distill_loss + q_loss
        if causal:
            total = total + disc_coef * info["disc_loss"]
        info.update(critic_loss=critic_loss, bc_flow_loss=bc_flow_loss, distill_loss=distill_loss, mse=mse)
        return total, info

    @partial(jax.jit, donate_argnums=0)
    def update(state, batch):
        p, target_p, opt_state, key = state
        key, sub = jax.random.split(key)
        grads, info = jax.grad(loss_fn, has_aux=True)(p, p, target_p, batch, sub)
        updates, opt_state = tx.update(grads, opt_state, p)
        new_p = optax.apply_updates(p, updates)
        target_p = jax.tree_util.tree_map(lambda c, tc: c * 0.005 + tc * 0.995, p["critic"], target_p)
        return (new_p, target_p, opt_state, key), info

    g = np.random.default_rng(0)
    batches = [
        dict(
            observations=jnp.asarray(g.standard_normal((batch_size, OBS_DIM)), jnp.float32),
            next_observations=jnp.asarray(g.standard_normal((batch_size, OBS_DIM)), jnp.float32),
            actions=jnp.asarray(g.uniform(-1, 1, (batch_size, ACT_DIM)), jnp.float32),
            rewards=jnp.asarray(-g.uniform(0, 1, batch_size), jnp.float32),
            masks=jnp.asarray(g.uniform(0, 1, batch_size) > 0.01, jnp.float32),
        )
        for _ in range(4)
    ]
    return update, (params, target, opt_state, rng), batches


def prepare(
    hidden: Sequence[int], batch_size: int, warmup: int, causal: bool = False
) -> Tuple[Callable[[int], float], float]:
    """The update after its first call (its time: compilation) and ``warmup`` more: ``(run, first_update_s)``,
    where ``run(n)`` times ``n`` more updates (seconds, until the results are ready)."""
    import jax

    update, state, batches = build(hidden, batch_size, causal=causal)
    start = time.perf_counter()
    state, info = update(state, batches[0])
    jax.block_until_ready(info)
    first = time.perf_counter() - start
    holder = [state]

    def run(n: int) -> float:
        start = time.perf_counter()
        state, info = holder[0], None
        for i in range(n):
            state, info = update(state, batches[i % 4])
        jax.block_until_ready((state, info))
        holder[0] = state
        return time.perf_counter() - start

    run(warmup)
    return run, first


def measure(
    hidden: Sequence[int], batch_size: int, windows: int, window_updates: int, warmup: int, causal: bool = False
) -> dict:
    """Median updates/s over ``windows`` timed windows of ``window_updates`` updates, after ``prepare``."""
    from benchmarks.jax_reference import timed_windows

    return timed_windows(*prepare(hidden, batch_size, warmup, causal=causal), windows, window_updates)


def main(argv: Optional[List[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter, net_spec

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.jax_fql",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Needs jax, flax and optax (pip install jax flax optax; not dependencies of the package). Cost of the defaults: one jax.jit compilation per network and algorithm, then 7 windows of 20 updates each. Run from the repository's root folder.",
    )
    parser.add_argument(
        "--nets", nargs="*", default=["4x512", "3x256"], type=net_spec, help="network sizes DEPTHxWIDTH"
    )
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--windows", type=int, default=7)
    parser.add_argument("--window-updates", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--algos", nargs="*", default=["fql"], choices=["fql", "cfql"], help="updates to time")
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="XLA CPU threads (sets XLA_FLAGS before jax is imported; default: XLA's own)",
    )
    parser.add_argument(
        "--json", action="store_true", help="one JSON line per result (for benchmarks.throughput --jax)"
    )
    parser.add_argument(
        "--serve",
        action="store_true",
        help="one algorithm and network: build and warm up, then time windows on request "
        "(benchmarks/jax_reference.py's ``serve``)",
    )
    args = parser.parse_args(argv)
    if args.serve and (len(args.nets) != 1 or len(args.algos) != 1):
        raise SystemExit("--serve takes one network (--nets) and one algorithm (--algos)")
    from benchmarks.jax_reference import import_jax, serve  # imports no jax at load: the flags must come first

    jax = import_jax(args.threads, "benchmarks.jax_fql", "jax flax optax")
    if not args.json:
        print(f"jax {jax.__version__}, devices {jax.devices()}, cores {os.cpu_count()}")
        print(f"{'impl':8} {'algo':5} {'net':6} {'batch':>5} {'updates/s':>10} {'(min-max)':>15} {'1st upd s':>9}")
    for name in args.nets:
        depth, width = (int(v) for v in name.split("x"))
        for algo in args.algos:
            if args.serve:
                run, first = prepare([width] * depth, args.batch_size, args.warmup, causal=algo == "cfql")
                ready = dict(
                    impl="jax", jax=jax.__version__, algo=algo, net=name, batch=args.batch_size, first_update_s=first
                )
                return serve(run, ready)
            r = measure(
                [width] * depth, args.batch_size, args.windows, args.window_updates, args.warmup, causal=algo == "cfql"
            )
            if args.json:
                print(
                    json.dumps(dict(r, impl="jax", jax=jax.__version__, algo=algo, net=name, batch=args.batch_size)),
                    flush=True,
                )
                continue
            span = "(" + format(r["min"], ".2f") + "-" + format(r["max"], ".2f") + ")"
            print(
                f"{'jax':8} {algo:5} {name:6} {args.batch_size:5d} {r['updates_per_s']:10.2f} {span:>15} "
                f"{r['first_update_s']:9.1f}",
                flush=True,
            )


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.jax_fql``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.jax_fql", argv)


if __name__ == "__main__":
    sys.exit(cli())
