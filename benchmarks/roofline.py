"""How far each family's training step is from what one CPU core allows.

    python benchmarks/roofline.py [--seconds 3] [--rounds 3] [--family css]

For every family's library step (the one `train` runs; one thread, batch 16, T = 10 and 25)
it prints:
  GFLOP      floating-point operations per model-iteration, counted by torch's flop counter
             from the operators' shapes: forward and backward, CSS's two updates;
  ms         the measured time per model-iteration (median of interleaved rounds);
  GFLOP/s    their ratio, and its fraction of this core's measured fp32 matmul peak;
  top ops    where the time goes: the step's operators with the largest share of its
             self CPU time (torch.profiler, one step).
The peak is the best of large square fp32 matmuls on one thread (and bf16, where the CPU has
AMX or AVX-512 BF16), measured in the same run, so a loaded machine lowers both together.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch
from torch.profiler import profile
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from train_speed import LIBRARY, cpu_name, measure  # noqa: E402

from skelrepro.training.scheduler import set_threads  # noqa: E402


def matmul_peak(dtype: torch.dtype, sizes=(1024, 2048), seconds: float = 1.0) -> float:
    """GFLOP/s of the best square matmul among ``sizes`` on this thread."""
    best = 0.0
    for n in sizes:
        a, b = torch.randn(n, n).to(dtype), torch.randn(n, n).to(dtype)
        a @ b
        count, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            a @ b
            count += 1
        best = max(best, 2 * n**3 * count / (time.perf_counter() - start) / 1e9)
    return best


def flops(step, k: int) -> float:
    """Floating-point operations of one call of ``step``, per model (``k`` models at once)."""
    step()
    counter = FlopCounterMode(display=False)
    with counter:
        step()
    return counter.get_total_flops() / k


def top_operators(step, n: int = 4) -> str:
    """The ``n`` operators with the largest share of one step's self CPU time."""
    with profile() as prof:
        step()
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events)
    return ", ".join(f"{e.key.removeprefix('aten::')} {100 * e.self_cpu_time_total / total:.0f}%"
                     for e in events[:n])


def bf16_capable() -> bool:
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    return " amx_bf16 " in flags or " avx512_bf16 " in flags


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="per case and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--family", choices=sorted(LIBRARY), action="append",
                        help="only these families (default: all)")
    args = parser.parse_args()
    set_threads(1)
    peak = matmul_peak(torch.float32)
    line = f"{cpu_name()}, torch {torch.__version__}, 1 thread: fp32 matmul peak {peak:.1f} GFLOP/s"
    if bf16_capable():
        line += f", bf16 {matmul_peak(torch.bfloat16):.1f} GFLOP/s"
    print(line, flush=True)
    print("| family | T | GFLOP per iteration | ms per iteration | GFLOP/s | of the fp32 peak | top operators (share of self CPU time) |")
    print("|---|---|---|---|---|---|---|")
    for family in args.family or LIBRARY:
        cases_of, name = LIBRARY[family]
        for t in (10, 25):
            k, step = cases_of(t, 16)[name]
            gflop = flops(step, k) / 1e9
            ms = measure({name: (k, step)}, args.seconds, args.rounds)[0][name]
            rate = gflop / (ms / 1000)
            print(f"| {family} | {t} | {gflop:.2f} | {ms:.1f} | {rate:.1f} | {100 * rate / peak:.0f}% | "
                  f"{top_operators(step)} |", flush=True)
    print(f"fp32 matmul peak again at the end: {matmul_peak(torch.float32):.1f} GFLOP/s")


if __name__ == "__main__":
    main()
