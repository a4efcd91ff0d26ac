"""Updates/s of the authors' JAX agents (the Value Flows code, github.com/chongyi-zheng/value-flows), for a
side-by-side with the baselines of this package.

    git clone https://github.com/chongyi-zheng/value-flows /path/to/value-flows   # not part of sb3_cfql
    pip install jax flax optax distrax ml_collections                                # what its agents import
    python -m benchmarks.jax_reference --agents-dir /path/to/value-flows --nets 3x256 --algos iql rebrac
    python -m benchmarks.throughput --jax --jax-python VENV/bin/python --ref-agents /path/to/value-flows \
        --nets 3x256 --algos iql rebrac fbrac iqn ifql value_flows causal_value_flows
        # ours and these agents side by side in one run, alternating (one table with the ratios)

The checkout stays outside this repository: ``--agents-dir`` is put on ``sys.path`` and ``agents.<name>``
imported from it. Each agent is built as the reference ``main.py`` builds it: ``<Agent>.create(seed,
example_batch, config)`` with its module's ``get_config()`` defaults, only ``actor_hidden_dims`` and
``value_hidden_dims`` set from ``--nets``, and an example batch carrying ``min_reward`` / ``max_reward``
(the reward range of the data; Value Flows clips its returns to ``[min, max] / (1 - discount)``). The timed
call is the agent's own ``agent.update(batch)`` (a ``jax.jit`` method of the agent); ReBRAC's is
``agent.update(batch, full_update=(i % actor_freq == 0))`` for update ``i = 1, 2, ...`` as in ``main.py``:
critic-only and full updates alternate (two compiled graphs, both compiled in the warm-up).

Our registry names map to the reference modules by ``REFERENCE_AGENTS``; ``causal_value_flows`` has no public
reference and is timed against ``agents/value_flows.py`` ("value_flows (ref)"). ``fql`` is the authors' FQL
agent of the same checkout (``agents/fql.py``), a second JAX side for FQL next to ``benchmarks/jax_fql.py``.
Batches are random with the cube-single shapes (28-dim observations, 5-dim actions, batch 256, rewards in
``[-1, 0]``, masks, and the next actions ReBRAC's loss reads), placed on the device once, as
``benchmarks/jax_fql.py`` does; so this measures speed only. ``--json`` prints one line per (algorithm,
network) with the keys of ``benchmarks/jax_fql.py``'s JSON (``updates_per_s``, ``min``, ``max``,
``first_update_s``, ``jax``, ...).
``--serve`` (one algorithm, one network) is the JAX side of ``benchmarks.throughput --jax``: it builds and
warms up the agent, then times windows of updates when asked (``serve``), so that the two sides' windows
alternate.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import pathlib
import statistics
import sys
import time
from typing import Callable, Dict, List, Optional, Sequence, TextIO, Tuple

OBS_DIM, ACT_DIM = 28, 5
#: our registry name -> the reference module under ``agents/``
REFERENCE_AGENTS = dict(
    iql="iql",
    rebrac="rebrac",
    fbrac="fbrac",
    iqn="iqn",
    ifql="ifql",
    fql="fql",  # the authors' FQL agent (benchmarks.throughput uses it with --fql-jax authors)
    value_flows="value_flows",
    causal_value_flows="value_flows",  # no public reference: the Value Flows agent stands in
)
#: the agents whose ``update`` takes ``full_update`` (delayed actor and target updates), as ``main.py`` lists
DELAYED_ACTOR = ("rebrac",)


def set_xla_threads(threads: Optional[int]) -> None:
    """XLA's CPU thread count (must run before jax is imported)."""
    if threads:
        os.environ["XLA_FLAGS"] = (
            os.environ.get("XLA_FLAGS", "") + f" --xla_cpu_multi_thread_eigen={'true' if threads > 1 else 'false'}"
            f" intra_op_parallelism_threads={threads}"
        ).strip()


def import_jax(threads: Optional[int], script: str, packages: str):
    """``jax``, imported after XLA's thread count is set; a clear exit naming ``script`` without it."""
    set_xla_threads(threads)
    try:
        import jax
    except ImportError as exc:
        raise SystemExit(f"{script} needs JAX: pip install {packages}") from exc
    return jax


def random_batch(rng, batch_size: int) -> Dict[str, object]:
    """A batch with the keys the reference ``Dataset.sample`` returns for these agents (cube-single shapes)."""
    masks = (rng.uniform(0, 1, batch_size) > 0.01).astype("float32")
    return dict(
        observations=rng.standard_normal((batch_size, OBS_DIM)).astype("float32"),
        actions=rng.uniform(-1, 1, (batch_size, ACT_DIM)).astype("float32"),
        next_observations=rng.standard_normal((batch_size, OBS_DIM)).astype("float32"),
        next_actions=rng.uniform(-1, 1, (batch_size, ACT_DIM)).astype("float32"),  # ReBRAC's actor penalty
        rewards=(-rng.uniform(0, 1, batch_size)).astype("float32"),
        masks=masks,
        terminals=1.0 - masks,
    )


def build(agents_dir: str, algo: str, hidden: List[int], batch_size: int, seed: int = 0):
    """The reference agent of ``algo`` with ``hidden`` actor and value layers, its update step
    ``step(agent, i) -> (agent, info)`` for update number ``i`` (from 1), and 4 device batches."""
    import jax.numpy as jnp
    import numpy as np

    if str(agents_dir) not in sys.path:
        sys.path.insert(0, str(agents_dir))
    module = importlib.import_module(f"agents.{REFERENCE_AGENTS[algo]}")
    agent_classes = importlib.import_module("agents").agents  # the name -> class dict main.py uses
    config = module.get_config()
    config["actor_hidden_dims"] = tuple(hidden)
    config["value_hidden_dims"] = tuple(hidden)
    rng = np.random.default_rng(seed)
    example = random_batch(rng, 1)
    example["min_reward"], example["max_reward"] = -1.0, 0.0  # the reward range of the random batches
    agent = agent_classes[config["agent_name"]].create(seed, example, config)
    batches = [{k: jnp.asarray(v) for k, v in random_batch(rng, batch_size).items()} for _ in range(4)]

    if config["agent_name"] in DELAYED_ACTOR:
        actor_freq = config["actor_freq"]

        def step(agent, i):
            return agent.update(batches[i % 4], full_update=(i % actor_freq == 0))
    else:

        def step(agent, i):
            return agent.update(batches[i % 4])

    return agent, step, config


def prepare(agent, step: Callable, warmup: int) -> Tuple[Callable[[int], float], float]:
    """The agent after its first update (its time: compilation) and ``warmup`` more (at least 2, so that both
    graphs of a delayed-actor agent are compiled): ``(run, first_update_s)``, where ``run(n)`` times ``n``
    more updates (seconds, until the results are ready)."""
    import jax

    state = dict(agent=agent, i=1)
    start = time.perf_counter()
    state["agent"], info = step(agent, 1)
    jax.block_until_ready((state["agent"], info))
    first = time.perf_counter() - start

    def run(n: int) -> float:
        start = time.perf_counter()
        agent, i = state["agent"], state["i"]
        for _ in range(n):
            i += 1
            agent, info = step(agent, i)
        jax.block_until_ready((agent, info))
        state["agent"], state["i"] = agent, i
        return time.perf_counter() - start

    run(max(warmup, 2))
    return run, first


def measure(agent, step: Callable, windows: int, window_updates: int, warmup: int) -> Dict[str, float]:
    """Median updates/s over ``windows`` timed windows of ``window_updates`` updates, after ``prepare``."""
    return timed_windows(*prepare(agent, step, warmup), windows, window_updates)


def timed_windows(run: Callable[[int], float], first: float, windows: int, window_updates: int) -> Dict[str, float]:
    """``windows`` windows of ``window_updates`` updates through ``run`` (a ``prepare``'s): the median, lowest
    and highest updates/s, and ``first_update_s``."""
    rates = [window_updates / run(window_updates) for _ in range(windows)]
    return dict(updates_per_s=statistics.median(rates), min=min(rates), max=max(rates), first_update_s=first)


def serve(
    run: Callable[[int], float],
    ready: Dict[str, object],
    stdin: Optional[TextIO] = None,
    stdout: Optional[TextIO] = None,
) -> None:
    """``--serve``: the JAX side of ``benchmarks.throughput --jax``'s paired windows. Prints ``ready`` as one
    JSON line, then answers each line ``N`` read from ``stdin`` with ``{"seconds": t}``, the time of ``N``
    more updates (timed here, so the pipe's latency is not in it); an empty line or the end of input ends it."""
    stdin, stdout = stdin or sys.stdin, stdout or sys.stdout  # (at call time: a replaced sys.stdin is seen)
    print(json.dumps(ready), file=stdout, flush=True)
    for line in stdin:
        if not line.strip():
            break
        print(json.dumps(dict(seconds=run(int(line)))), file=stdout, flush=True)


def main(argv: Optional[List[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter, net_spec

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.jax_reference",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Needs jax, flax, optax, distrax and ml_collections, and a checkout of the Value Flows code (--agents-dir). Cost of the defaults: one jax.jit compilation per network and agent, then 7 windows of 20 updates each. Run from the repository's root folder.",
    )
    parser.add_argument("--agents-dir", required=True, help="a checkout of github.com/chongyi-zheng/value-flows")
    parser.add_argument(
        "--nets", nargs="*", default=["4x512", "3x256"], type=net_spec, help="network sizes DEPTHxWIDTH"
    )
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--windows", type=int, default=7)
    parser.add_argument("--window-updates", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument(
        "--algos",
        nargs="*",
        default=["iql"],
        choices=list(REFERENCE_AGENTS),
        help="our registry names (causal_value_flows: the Value Flows agent)",
    )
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
        help="one algorithm and network: build and warm up, then time windows on request (``serve``)",
    )
    args = parser.parse_args(argv)
    if args.serve and (len(args.nets) != 1 or len(args.algos) != 1):
        raise SystemExit("--serve takes one network (--nets) and one algorithm (--algos)")
    agents_dir = pathlib.Path(args.agents_dir).resolve()
    if not (agents_dir / "agents" / "__init__.py").is_file():
        raise SystemExit(f"--agents-dir {args.agents_dir}: no agents/__init__.py (a value-flows checkout is expected)")
    jax = import_jax(args.threads, "benchmarks.jax_reference", "jax flax optax distrax ml_collections")
    if not args.json:
        print(f"jax {jax.__version__}, devices {jax.devices()}, cores {os.cpu_count()}; agents: {agents_dir}")
        print(
            f"{'impl':8} {'algo':18} {'agent':12} {'net':6} {'batch':>5} {'updates/s':>10} {'(min-max)':>15} {'1st upd s':>9}"
        )
    for name in args.nets:
        depth, width = (int(v) for v in name.split("x"))
        for algo in args.algos:
            agent, step, config = build(agents_dir, algo, [width] * depth, args.batch_size)
            info = dict(
                impl="jax-ref",
                jax=jax.__version__,
                algo=algo,
                agent=REFERENCE_AGENTS[algo],
                net=name,
                batch=args.batch_size,
                threads=args.threads,
                actor_freq=config.get("actor_freq") if config["agent_name"] in DELAYED_ACTOR else None,
            )
            if args.serve:
                run, first = prepare(agent, step, args.warmup)
                return serve(run, dict(info, first_update_s=first))
            r = measure(agent, step, args.windows, args.window_updates, args.warmup)
            if args.json:
                print(json.dumps(dict(r, **info)), flush=True)
                continue
            span = "(" + format(r["min"], ".2f") + "-" + format(r["max"], ".2f") + ")"
            print(
                f"{'jax-ref':8} {algo:18} {info['agent']:12} {name:6} {args.batch_size:5d} {r['updates_per_s']:10.2f} "
                f"{span:>15} {r['first_update_s']:9.1f}",
                flush=True,
            )


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.jax_reference``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.jax_reference", argv)


if __name__ == "__main__":
    sys.exit(cli())
