"""Training throughput of every registered algorithm (``sb3_cfql.ALGOS``): updates/s, achieved GFLOP/s and
the ratio to this machine's GEMM rate.

    python -m benchmarks.throughput                       # state agents, CPU (and CUDA when present)
    python -m benchmarks.throughput --pixels              # adds the pixel agent (IMPALA x 4 encoders)
    python -m benchmarks.throughput --device cuda --pixels
    python -m benchmarks.throughput --threads 2 --windows 7 --window-updates 20
    python -m benchmarks.throughput --no-state --eval          # evaluation episodes/s over VecEnvs of N envs
    python -m benchmarks.throughput --modes eager compile bf16 compile+bf16   # the explicit modes
    python -m benchmarks.throughput --threads 2 --nets 3x256 4x512 --algos fql cfql --jax \
        --jax-python /path/to/jax-venv/bin/python        # side by side with benchmarks/jax_fql.py, one table
    python -m benchmarks.throughput --threads 2 --nets 3x256 --jax --jax-python /path/to/jax-venv/bin/python \
        --ref-agents /path/to/value-flows                # every algorithm; baselines against the authors' agents

Each configuration runs full updates (``train_step``: every loss, backward, Polyak, Adam) on random
batches of the cube-single shapes (state: 28-dim observations, 5-dim actions; pixels: 3 stacked 64x64 RGB
frames), after warm-up, and reports the median updates/s over several timed windows. FLOPs of one update
are counted with ``torch.utils.flop_counter`` (matmuls and convolutions, forward and backward), and the
GEMM reference is a ``256 x 512 x 512`` fp32 matmul timed in the same run.

Modes: ``default`` (the constructor's defaults, as a long ``learn`` call sets them up: ``torch_compile="auto"``
chooses for a run of 1M updates; CFQL, FQL and IFQL then run in bf16 on a CPU with bf16 units, ``precision="auto"``),
``default+bf16`` (the same with ``precision="bf16"``: bf16 for every algorithm), ``eager`` (``torch_compile=False``, fp32), ``compile``
(``torch_compile=True``: the loss graph, forward and backward, compiled by inductor; its compilation is in
the warm-up, not in the timed windows, and is printed as "1st upd s"), ``bf16``
(``precision="bf16"``: matmuls under bfloat16 autocast) and ``compile+bf16``; on CUDA also ``graphs`` and ``graphs+bf16`` (compiled with
``mode="reduce-overhead"``: CUDA graphs). FLOPs are counted on the eager model (the same arithmetic).

``--jax`` times a JAX update of each algorithm in the same run, in a separate process started with
``--jax-python`` (a Python with jax, flax and optax: JAX is no dependency of the package), with the same thread
count. Both sides are built and warmed up first; then their timed windows alternate (JAX first in every other
window, a short rest before each), so that each pair of windows sees the same machine state, and each of
``--rounds`` rounds starts a fresh JAX process and fresh models. It ends with one table: the median updates/s
of each side in every round, the median over all pairs of windows of ours / JAX, and which JAX side the row
used. FQL and CFQL run our JAX writing of
their updates (``benchmarks/jax_fql.py``); the baselines run the authors' JAX agents
(``benchmarks/jax_reference.py``) from a checkout of github.com/chongyi-zheng/value-flows given with
``--ref-agents`` (it stays outside this repository); Causal Value Flows, which has no public reference, runs
against the Value Flows agent ("value_flows (ref)"). ``--fql-jax authors`` times FQL against the authors' own
FQL agent (``agents/fql.py`` of that checkout) instead of ``benchmarks/jax_fql.py``; CFQL, which has no public
JAX code, always runs ``benchmarks/jax_fql.py``. Without ``--algos``, ``--jax`` compares FQL and CFQL, and
every algorithm when ``--ref-agents`` is given.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from torch.utils.flop_counter import FlopCounterMode

from benchmarks.jax_reference import REFERENCE_AGENTS
from sb3_cfql import ALGOS, get_algo
from sb3_cfql.common.offline_algorithm import OfflineAlgorithm

OBS_DIM, ACT_DIM = 28, 5


class _ShapeEnv(gym.Env):
    """An env with the cube-single spaces (state or stacked pixels); never stepped."""

    def __init__(self, pixels: bool):
        if pixels:
            self.observation_space = gym.spaces.Box(0, 255, (9, 64, 64), np.uint8)
        else:
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-1, 1, (ACT_DIM,), np.float32)

    def reset(self, *, seed=None, options=None):
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def random_batches(n: int, batch_size: int, pixels: bool, device: th.device) -> List[ReplayBufferSamples]:
    g = th.Generator().manual_seed(0)
    out = []
    for _ in range(n):
        if pixels:
            obs = th.randint(0, 256, (batch_size, 9, 64, 64), generator=g, dtype=th.uint8)
            nxt = th.randint(0, 256, (batch_size, 9, 64, 64), generator=g, dtype=th.uint8)
        else:
            obs, nxt = th.randn(batch_size, OBS_DIM, generator=g), th.randn(batch_size, OBS_DIM, generator=g)
        out.append(
            ReplayBufferSamples(
                observations=obs.to(device),
                actions=(th.rand(batch_size, ACT_DIM, generator=g) * 2 - 1).to(device),
                next_observations=nxt.to(device),
                dones=(th.rand(batch_size, 1, generator=g) < 0.01).float().to(device),
                rewards=-th.rand(batch_size, 1, generator=g).to(device),
            )
        )
    return out


def _sync(device: th.device) -> None:
    if device.type == "cuda":
        th.cuda.synchronize(device)


def gemm_gflops(device: th.device, m: int = 256, k: int = 512, n: int = 512, seconds: float = 1.0) -> float:
    """fp32 GEMM rate of this machine for the MLP layer shape, in GFLOP/s."""
    a, b = th.randn(m, k, device=device), th.randn(k, n, device=device)
    for _ in range(10):
        a @ b
    _sync(device)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(20):
            a @ b
        count += 20
    _sync(device)
    return 2.0 * m * k * n * count / (time.perf_counter() - start) / 1e9


def make_model(
    algo: str, net_arch: List[int], pixels: bool, batch_size: int, device: str, **kwargs
) -> OfflineAlgorithm:
    cls = get_algo(algo)
    policy = "CnnPolicy" if pixels else "MlpPolicy"
    return cls(
        policy,
        _ShapeEnv(pixels),
        policy_kwargs=dict(net_arch=net_arch),
        batch_size=batch_size,
        frame_stack=3 if pixels else 1,
        p_aug=0.5 if pixels else 0.0,
        device=device,
        seed=0,
        **kwargs,
    )


def update(model: OfflineAlgorithm, batch: ReplayBufferSamples, planned_updates: Optional[int] = None) -> None:
    """One training update, counted (schedules such as ReBRAC's delayed actor follow the update count):
    ``OfflineAlgorithm.train_step``, the path of ``learn``."""
    model.train_step(batch, planned_updates=planned_updates)


def flops_per_update(model: OfflineAlgorithm, batch: ReplayBufferSamples, n: int = 2) -> float:
    """FLOPs of one update, averaged over ``n`` consecutive updates (ReBRAC trains its actor every second)."""
    counter = FlopCounterMode(display=False)
    with counter:
        for _ in range(n):
            update(model, batch)
    return float(counter.get_total_flops()) / n


def prepare(
    algo: str,
    net_arch: List[int],
    batch_size: int,
    pixels: bool,
    device: th.device,
    warmup: int,
    mode: str = "eager",
    count_flops: bool = True,
    **kwargs,
) -> Tuple[Callable[[int], float], Dict[str, object]]:
    """A model of ``algo`` in ``mode`` after its first update (compilation included) and ``warmup`` more (at
    least 2: both graphs of an algorithm with a delayed actor): ``(run, info)``, where ``run(n)`` times ``n``
    more updates (seconds) and ``info`` has ``compiled``, ``precision`` ("fp32" or "bf16"), ``first_update_s``
    and ``gflop_per_update``
    (counted on an eager model; None without ``count_flops``)."""
    batches = random_batches(4, batch_size, pixels, device)
    flops = None
    if count_flops:
        flops = flops_per_update(make_model(algo, net_arch, pixels, batch_size, str(device), **kwargs), batches[0])
    model = make_model(algo, net_arch, pixels, batch_size, str(device), **mode_kwargs(mode), **kwargs)
    if hasattr(model, "disc_decay_steps"):
        model.disc_decay_steps = 1_000_000
    # "default": what a long learn() call chooses under torch_compile="auto" and precision="auto"
    planned = LONG_RUN if mode.startswith("default") else None
    start = time.perf_counter()
    update(model, batches[0], planned_updates=planned)  # compiles in the compile modes
    _sync(device)
    first = time.perf_counter() - start

    def run(n: int) -> float:
        start = time.perf_counter()
        for i in range(n):
            update(model, batches[i % len(batches)])
        _sync(device)
        return time.perf_counter() - start

    run(max(warmup, 2))
    info = dict(
        compiled=model.numerics["compiled"],
        precision=model.numerics["precision"],
        first_update_s=first,
        gflop_per_update=None if flops is None else flops / 1e9,
    )
    return run, info


def measure(
    algo: str,
    net_arch: List[int],
    batch_size: int,
    pixels: bool,
    device: th.device,
    windows: int,
    window_updates: int,
    warmup: int,
    mode: str = "eager",
    **kwargs,
) -> Dict[str, float]:
    """Median updates/s over ``windows`` timed windows of ``window_updates`` updates, after ``prepare``."""
    run, info = prepare(algo, net_arch, batch_size, pixels, device, warmup, mode=mode, **kwargs)
    rates = [window_updates / run(window_updates) for _ in range(windows)]
    median = statistics.median(rates)
    return dict(
        info,
        updates_per_s=median,
        min=min(rates),
        max=max(rates),
        gflops=median * info["gflop_per_update"],
    )


MODES = ("default", "default+bf16", "eager", "compile", "bf16", "compile+bf16", "graphs", "graphs+bf16")
#: the length of run the "default" mode stands for (the reference's 1M offline updates)
LONG_RUN = 1_000_000
#: the algorithms whose update benchmarks/jax_fql.py writes in JAX
JAX_ALGOS = ("fql", "cfql")


def mode_kwargs(mode: str) -> Dict[str, object]:
    """The algorithm's keyword arguments of a benchmark mode ("graphs": compiled with CUDA graphs, CUDA only;
    "default": none, the constructor's defaults; "default+bf16": those with ``precision="bf16"``)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if mode == "default":
        return {}
    if mode == "default+bf16":
        return dict(precision="bf16")
    parts = mode.split("+")
    compile_arg: object = dict(mode="reduce-overhead") if "graphs" in parts else "compile" in parts
    return dict(torch_compile=compile_arg, precision="bf16" if "bf16" in parts else "fp32")


def main(argv: Optional[List[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter, net_spec

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.throughput",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Cost of the defaults: every algorithm at 4x512, 3x256 and 2x64 in the default mode, which compiles each configuration first as a long run would (a cold compilation took 150-200 s on 2 cores, docs/speed.md: more than an hour in all); --modes eager times without compiling. Run from the repository's root folder.",
    )
    parser.add_argument("--device", nargs="*", default=None, help="devices (default: cpu, and cuda when present)")
    parser.add_argument("--threads", type=int, default=None, help="torch.set_num_threads (default: torch's own)")
    parser.add_argument("--pixels", action="store_true", help="also measure the pixel agent")
    parser.add_argument("--state", action=argparse.BooleanOptionalAction, default=True, help="measure the state agents")
    parser.add_argument("--windows", type=int, default=5, help="timed windows per configuration")
    parser.add_argument("--window-updates", type=int, default=10, help="updates per timed window")
    parser.add_argument("--warmup", type=int, default=5, help="untimed updates first")
    parser.add_argument("--pixel-batches", type=int, nargs="*", default=[256, 32])
    parser.add_argument(
        "--algos",
        nargs="*",
        default=None,
        choices=list(ALGOS),
        help="registered algorithms (default: all; with --jax, those it has a JAX side for)",
    )
    parser.add_argument("--modes", nargs="*", default=["default"], choices=list(MODES), help="precision/compile modes")
    parser.add_argument(
        "--nets", nargs="*", default=["4x512", "3x256", "2x64"], type=net_spec, help="state network sizes"
    )
    parser.add_argument("--eval", action="store_true", help="also measure evaluation episodes/s (cube-single env)")
    parser.add_argument("--eval-envs", type=int, nargs="*", default=[1, 4, 10])
    parser.add_argument(
        "--jax",
        action="store_true",
        help="also time a JAX update in this run (benchmarks/jax_fql.py: FQL, CFQL; with --ref-agents "
        "benchmarks/jax_reference.py: the baselines)",
    )
    parser.add_argument(
        "--jax-python", default=None, help="the Python that has jax, flax and optax (default: this one)"
    )
    parser.add_argument(
        "--ref-agents",
        default=None,
        metavar="DIR",
        help="with --jax: a checkout of github.com/chongyi-zheng/value-flows (the baselines' JAX agents)",
    )
    parser.add_argument(
        "--fql-jax",
        choices=["ours", "authors"],
        default="ours",
        help="with --jax: FQL's JAX side, benchmarks/jax_fql.py (ours) or the authors' agents/fql.py "
        "from --ref-agents (authors)",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=2,
        help="with --jax: rounds, each a fresh JAX process and fresh models timed in alternating windows",
    )
    args = parser.parse_args(argv)

    if args.threads:
        th.set_num_threads(args.threads)
    if args.jax:
        return side_by_side(args)
    if args.algos is None:
        args.algos = list(ALGOS)
    devices = args.device or (["cpu", "cuda"] if th.cuda.is_available() else ["cpu"])
    print(f"torch {th.__version__}, threads {th.get_num_threads()}, cores {os.cpu_count()}")
    state_configs = [(name, [int(name.split("x")[1])] * int(name.split("x")[0]), 256) for name in args.nets]
    header = f"{'device':6} {'agent':6} {'algo':6} {'net':6} {'mode':12} {'batch':>5} {'updates/s':>10} {'(min-max)':>15} {'GFLOP/upd':>9} {'GFLOP/s':>8} {'GEMM':>7} {'ratio':>6} {'1st upd s':>9}"
    for dev_name in devices:
        device = th.device(dev_name)
        gemm = gemm_gflops(device)
        print(f"\n{dev_name}: fp32 GEMM 256x512x512 = {gemm:.0f} GFLOP/s")
        print(header)
        rows = []
        if args.state:
            rows += [
                ("state", algo, name, arch, batch, mode)
                for name, arch, batch in state_configs
                for algo in args.algos
                for mode in args.modes
            ]
        if args.pixels:
            rows += [
                ("pixels", algo, "4x512", [512] * 4, b, mode)
                for b in args.pixel_batches
                for algo in args.algos
                for mode in args.modes
            ]
        for agent, algo, name, arch, batch, mode in rows:
            if "graphs" in mode and device.type != "cuda":
                print(
                    f"{dev_name:6} {agent:6} {algo:6} {name:6} {mode:12} {batch:5d}  (CUDA graphs need a CUDA device; skipped)"
                )
                continue
            pixels = agent == "pixels"
            windows = max(2, args.windows // 2) if pixels and device.type == "cpu" else args.windows
            per_window = max(2, args.window_updates // 5) if pixels and device.type == "cpu" else args.window_updates
            warmup = 2 if pixels and device.type == "cpu" else args.warmup
            r = measure(algo, arch, batch, pixels, device, windows, per_window, warmup, mode=mode)
            print(
                f"{dev_name:6} {agent:6} {algo:6} {name:6} {mode:12} {batch:5d} {r['updates_per_s']:10.2f} "
                f"{'(' + format(r['min'], '.2f') + '-' + format(r['max'], '.2f') + ')':>15} {r['gflop_per_update']:9.2f} "
                f"{r['gflops']:8.1f} {gemm:7.0f} {r['gflops'] / gemm:6.2f} {r['first_update_s']:9.1f}",
                flush=True,
            )

    if args.eval:
        measure_evaluation(args.eval_envs, devices[0])


def _our_jax_update(algo: str, fql_jax: str = "ours") -> bool:
    """Whether ``algo``'s JAX side is ``benchmarks/jax_fql.py`` (FQL unless ``fql_jax="authors"``; CFQL always)."""
    return algo in JAX_ALGOS and not (algo == "fql" and fql_jax == "authors")


def jax_side(algo: str, fql_jax: str = "ours") -> str:
    """Which JAX update ``--jax`` times for ``algo``: our JAX writing of it or the authors' agent."""
    if _our_jax_update(algo, fql_jax):
        return "ours in JAX (jax_fql.py)"
    agent = REFERENCE_AGENTS[algo]
    stand_in = f", {agent} (ref)" if agent != algo else ""
    return f"authors' agents/{agent}.py{stand_in}"


def jax_script(algo: str, ref_agents: Optional[str] = None, fql_jax: str = "ours") -> List[str]:
    """The module (and its arguments) that times ``algo`` in JAX: ``benchmarks.jax_fql`` for FQL and CFQL,
    else ``benchmarks.jax_reference`` on the authors' agents in ``ref_agents`` (refused without it); with
    ``fql_jax="authors"`` FQL too runs the authors' agent."""
    if _our_jax_update(algo, fql_jax):
        return ["-m", "benchmarks.jax_fql"]
    if algo not in REFERENCE_AGENTS:
        raise SystemExit(f"--jax has no JAX update for {algo}")
    if not ref_agents:
        if algo == "fql":
            raise SystemExit(
                "--fql-jax authors times FQL against the authors' agents/fql.py: give --ref-agents DIR, "
                "a checkout of github.com/chongyi-zheng/value-flows"
            )
        raise SystemExit(
            f"--jax times {algo} against the authors' JAX agent: give --ref-agents DIR, a checkout "
            f"of github.com/chongyi-zheng/value-flows (or compare {', '.join(JAX_ALGOS)} only)"
        )
    return ["-m", "benchmarks.jax_reference", "--agents-dir", str(ref_agents)]


def jax_command(
    python: str,
    algo: str,
    net: str,
    threads: Optional[int],
    warmup: int,
    ref_agents: Optional[str] = None,
    fql_jax: str = "ours",
) -> List[str]:
    """The command line of the JAX side of one (algorithm, network): its script with ``--serve``."""
    command = [
        python,
        *jax_script(algo, ref_agents, fql_jax),
        "--serve",
        "--json",
        "--nets",
        net,
        "--algos",
        algo,
        "--warmup",
        str(warmup),
    ]
    if threads:
        command += ["--threads", str(threads)]
    return command


class JaxWorker:
    """The JAX side of the paired windows: ``command`` (``jax_command``: the script with ``--serve``) in its own
    process, which builds and warms up the update, reports ``ready`` (its first JSON line: ``first_update_s``,
    ``jax``, ...) and then times ``window(n)`` updates when asked. A worker that dies names its command and the
    end of its stderr."""

    def __init__(self, command: List[str], cwd: Optional[pathlib.Path] = None):
        self.command = command
        self._stderr = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen(
            command, cwd=cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr, text=True
        )
        try:
            self.ready = self._answer()
        except BaseException:
            self.close()
            raise

    def _answer(self) -> Dict[str, object]:
        while True:
            line = self.process.stdout.readline()
            if line.startswith("{"):
                return json.loads(line)
            if not line:  # the worker ended
                self.process.wait()
                self._stderr.seek(0)
                raise SystemExit(f"{self.command[2]} failed ({' '.join(self.command)}):\n{self._stderr.read()[-2000:]}")

    def window(self, n: int) -> float:
        """Seconds of ``n`` more JAX updates (timed in the worker)."""
        try:
            self.process.stdin.write(f"{n}\n")
            self.process.stdin.flush()
        except BrokenPipeError:
            pass  # the worker died: ``_answer`` reports it
        return float(self._answer()["seconds"])

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                self.process.stdin.write("\n")
                self.process.stdin.close()
            except OSError:
                pass
            try:
                self.process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._stderr.close()

    def __enter__(self) -> JaxWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start_jax_worker(
    python: str,
    algo: str,
    net: str,
    threads: Optional[int],
    warmup: int,
    ref_agents: Optional[str] = None,
    fql_jax: str = "ours",
) -> JaxWorker:
    """The JAX side of ``algo`` at ``net``, warmed up (``JaxWorker`` over ``jax_command``, run from the repo root)."""
    return JaxWorker(
        jax_command(python, algo, net, threads, warmup, ref_agents, fql_jax),
        cwd=pathlib.Path(__file__).resolve().parent.parent,
    )


def _rate(updates_per_s: float) -> str:
    """An updates/s value for the table: one decimal from 10 up, three significant digits below."""
    return f"{updates_per_s:.1f}" if updates_per_s >= 10 else f"{updates_per_s:.3g}"


#: seconds of rest before each timed window of ``--jax``, so that the other side's idle threads stop spinning
PAIR_GAP_S = 0.05


def stolen_seconds() -> Optional[float]:
    """CPU time the hypervisor has given to other machines while this one wanted to run, summed over its CPUs
    since boot (``/proc/stat``'s steal column; None where it cannot be read). On a shared virtual machine
    this is what makes the same update run at different speeds from one minute to the next."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def side_by_side(args: argparse.Namespace) -> None:
    """``--jax``: for each round, network and algorithm, the JAX update (``start_jax_worker``: its own process)
    and ours in every mode, built and warmed up, then ``--windows`` windows of ``--window-updates`` updates
    each, the two sides' windows alternating (JAX first in every other window), so that both see the same
    machine state within a pair; then one table: the median updates/s of each round and the median (and the
    range) over all pairs of ours / JAX."""
    if args.algos is None:
        algos = [a for a in ALGOS if a in JAX_ALGOS or (args.ref_agents and a in REFERENCE_AGENTS)]
    else:
        algos = list(dict.fromkeys(args.algos))
    fql_jax = args.fql_jax
    for algo in algos:  # refuse before anything is timed
        jax_script(algo, args.ref_agents, fql_jax)
    python = args.jax_python or sys.executable
    device = th.device((args.device or ["cpu"])[0])
    print(
        f"torch {th.__version__}, threads {th.get_num_threads()}, cores {os.cpu_count()}, device {device}; "
        f"JAX: {python}" + (f"; authors' agents: {args.ref_agents}" if args.ref_agents else "")
    )
    n = args.window_updates
    results: Dict[tuple, List[float]] = {}  # per-round medians
    ratios: Dict[tuple, List[float]] = {}  # ours / JAX of every pair of windows
    firsts: Dict[tuple, float] = {}
    compiled: Dict[tuple, bool] = {}
    precisions: Dict[tuple, Optional[str]] = {}
    steal: Dict[tuple, List[float]] = {}  # per round: the share of the CPUs' time stolen during the windows
    for round_index in range(args.rounds):
        for name in args.nets:
            arch = [int(name.split("x")[1])] * int(name.split("x")[0])
            for algo in algos:
                with start_jax_worker(
                    python, algo, name, args.threads, args.warmup, args.ref_agents, fql_jax
                ) as worker:
                    firsts.setdefault((algo, name, "jax"), float(worker.ready["first_update_s"]))
                    runs: Dict[str, Callable[[int], float]] = {}
                    for mode in args.modes:
                        runs[mode], info = prepare(
                            algo, arch, 256, False, device, args.warmup, mode=mode, count_flops=False
                        )
                        firsts.setdefault((algo, name, mode), info["first_update_s"])
                        compiled[(algo, name, mode)] = info["compiled"]
                        precisions[(algo, name, mode)] = info.get("precision")
                    rates: Dict[str, List[float]] = {side: [] for side in ("jax", *args.modes)}
                    stolen_before, window_seconds = stolen_seconds(), 0.0
                    for window in range(args.windows):
                        sides = ["jax", *args.modes] if window % 2 == 0 else [*args.modes, "jax"]
                        for side in sides:
                            time.sleep(PAIR_GAP_S)
                            start = time.perf_counter()
                            seconds = worker.window(n) if side == "jax" else runs[side](n)
                            window_seconds += time.perf_counter() - start
                            rates[side].append(n / seconds)
                    stolen_after = stolen_seconds()
                    if stolen_before is not None and stolen_after is not None and window_seconds > 0:
                        # (the rests between windows are short; their stolen time is counted as the windows')
                        share = (stolen_after - stolen_before) / (window_seconds * (os.cpu_count() or 1))
                        steal.setdefault((algo, name), []).append(share)
                jax_median = statistics.median(rates["jax"])
                results.setdefault((algo, name, "jax"), []).append(jax_median)
                print(
                    f"round {round_index + 1} {algo:18} {name:6} jax {worker.ready['jax']:8} {jax_median:8.2f} updates/s",
                    flush=True,
                )
                for mode in args.modes:
                    results.setdefault((algo, name, mode), []).append(statistics.median(rates[mode]))
                    ratios.setdefault((algo, name, mode), []).extend(o / j for o, j in zip(rates[mode], rates["jax"]))
                    print(
                        f"round {round_index + 1} {algo:18} {name:6} ours {mode:12} {statistics.median(rates[mode]):8.2f} "
                        f"updates/s",
                        flush=True,
                    )
    print(
        f"\nupdates/s at batch 256, {th.get_num_threads()} threads: the median of each round's {args.windows} windows "
        f"of {n} updates, rounds separated by '/'; ratio = the median over all pairs of alternating windows of "
        "ours / JAX (in brackets: the lowest and highest pair)"
    )
    header = "| algo | net | JAX side | JAX (jit) |" + "".join(f" ours, {m} | ratio |" for m in args.modes)
    print(header)
    print("|" + "---|" * (4 + 2 * len(args.modes)))
    for name in args.nets:
        for algo in algos:
            jax_rates = results[(algo, name, "jax")]
            row = f"| {algo} | {name} | {jax_side(algo, fql_jax)} | {' / '.join(_rate(v) for v in jax_rates)} |"
            for mode in args.modes:
                precision = precisions[(algo, name, mode)]
                tag = f" (compiled, {precision})" if compiled[(algo, name, mode)] and mode.startswith("default") else ""
                pairs = ratios[(algo, name, mode)]
                row += (
                    f" {' / '.join(_rate(v) for v in results[(algo, name, mode)])}{tag} | "
                    f"{statistics.median(pairs):.2f}x ({min(pairs):.2f}-{max(pairs):.2f}) |"
                )
            print(row)
    if any(not _our_jax_update(a, fql_jax) for a in algos):
        print(
            "\nJAX side: 'ours in JAX' is benchmarks/jax_fql.py (our JAX writing of the FQL/CFQL update); "
            "'authors'' is the agent of the Value Flows code (benchmarks/jax_reference.py), its get_config() "
            "defaults with the row's hidden sizes; '(ref)' marks a stand-in (no public reference of that algorithm)"
        )
    if steal:
        print(
            "\nCPU time stolen by the hypervisor during the timed windows (/proc/stat, per round; above a few "
            "percent the machine was shared and the rates of that round are less comparable): "
            + ", ".join(f"{a} {n} {' / '.join(f'{100 * v:.0f}%' for v in values)}" for (a, n), values in steal.items())
        )
    print(
        "\nfirst update (s; compilation included): "
        + ", ".join(f"{a} {n} {m} {v:.1f}" for (a, n, m), v in firsts.items())
    )


def measure_evaluation(n_envs_list: List[int], device: str, episodes: int = 20) -> None:
    """Episodes/s of ``sb3_cfql.evaluate`` (one batched policy call per step for all envs) on cube-single."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import sb3_cfql

    task = "cube-single-singletask-task1-v0"
    algo = list(ALGOS)[-1]
    model = make_model(algo, [512] * 4, False, 256, device)  # cube-single spaces: 28-dim state, 5-dim action
    print(f"\nevaluation: {task}, {get_algo(algo).__name__} 4x512 policy, {episodes} episodes of 200 steps")
    print(f"{'n_envs':>6} {'episodes/s':>10} {'env steps/s':>11}")
    for n_envs in n_envs_list:
        venv = sb3_cfql.make_vec_env(task, n_envs=n_envs)
        result = sb3_cfql.evaluate(model, venv, n_eval_episodes=episodes, seed=0)
        print(
            f"{n_envs:6d} {result['episodes_per_s']:10.2f} {result['episodes_per_s'] * result['length_mean']:11.0f}",
            flush=True,
        )
        venv.close()


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.throughput``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.throughput", argv)


if __name__ == "__main__":
    sys.exit(cli())
