"""ms per model-iteration of SkelNet or C-RNN training, measured side by side in one run.

    python benchmarks/train_speed.py [--t-out 25] [--seconds 5]
    python benchmarks/train_speed.py --family crnn [--t-out 10]
    python benchmarks/train_speed.py --family rrnn [--t-out 10]
    python benchmarks/train_speed.py --family css
    python benchmarks/train_speed.py --save   # every registered family's library step at T = 10
                                              # and 25, written as the speeds `train --plan` reads

Compares (1 torch thread, batch 16, code widths 128-256-128, long-term rollout):
  naive      a textbook port (five nn.Sequential branches, autograd, torch.optim.SGD),
             one model after another;
  autograd   the stacked model through autograd (the previous trainer's step), K = 15;
  K=1        the library's hand-written step with one model;
  K=15       the library's hand-written step with fifteen models at once.
C-RNN (1 thread, batch 16, hidden 1024, H3.6M dims, the converging loss, Adam, clip 5):
  naive      the two passes one after the other through autograd (the model's reference
             path, ``loss(hand_written=False)``);
  lockstep   the library's step: both passes as one batch, hand-written backward;
  bf16       the same step with its matmuls in bfloat16 (variant ``crnn_bf16``).
RRNN (1 thread, batch 16, hidden 1024, 49 encoder + T decoder steps, SGD, clip 5):
  naive      the step-by-step autograd rollout (``loss(hand_written=False)``);
  library    the same rollout with the hand-written backward (gru_rollout.py);
  bf16       the same with its matmuls in bfloat16 (variant ``rrnn_bf16``).
CSS (1 thread, batch 16, H3.6M, one iteration = a discriminator and a generator update, each
on its own batch, 25 predicted frames; ``--t-out`` is ignored):
  denormals  the GAN iteration with denormal floats kept (torch's default);
  gan        the library's step (``train_step``: denormals flushed while it runs);
  no_gan     the reconstruction-only variant ``css_no_gan`` (no discriminator update).
Merging (``--save`` only): one iteration of the Merging network over its two frozen
upstream models (a spatial SkelNet and a C-RNN, both predicting every batch).
The machine is noisy: the cases are interleaved round-robin and the median is reported.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import torch
from torch import nn

from skelrepro.data.parts import get_partition
from skelrepro.data.specs import get_spec
from skelrepro.experiments.cost import SPEEDS
from skelrepro.models.crnn import CRNN
from skelrepro.models.family import dims
from skelrepro.models.crnn import VARIANTS as CRNN_VARIANTS
from skelrepro.models.css import CSS, PADDING
from skelrepro.models.css import VARIANTS as CSS_VARIANTS
from skelrepro.models.merging import VARIANTS as MERGING_VARIANTS
from skelrepro.models.merging import Merging
from skelrepro.models.rrnn import RRNN
from skelrepro.models.rrnn import VARIANTS as RRNN_VARIANTS
from skelrepro.models.registry import FAMILIES, get_family
from skelrepro.models.skelnet import VARIANTS, ClippedSGD, StackedSkelNet
from skelrepro.training.scheduler import set_threads
from skelrepro.training.snapshots import forecast


class NaiveSkelNet(nn.Module):
    def __init__(self, dims=(128, 256, 128)):
        super().__init__()
        groups = get_partition("h36m", "five").groups
        self.groups = [list(g) for g in groups]
        h1, h2, h3 = dims
        act = lambda: nn.Sequential(nn.LeakyReLU(0.2), nn.Dropout(0.2))  # noqa: E731
        self.branches = nn.ModuleList(
            nn.Sequential(nn.Linear(len(g), h1), act(), nn.Linear(h1, h2), act(), nn.Linear(h2, h3), act())
            for g in groups)
        self.shared = nn.Sequential(nn.Linear(len(groups) * h3, 54), act())

    def forward(self, x):
        return x + self.shared(torch.cat([b(x[:, g]) for b, g in zip(self.branches, self.groups)], -1))


def naive_iteration(model, opt, x, target):
    opt.zero_grad()
    preds, cur = [], x
    for _ in range(target.shape[1]):
        cur = model(cur)
        preds.append(cur)
    loss = (torch.stack(preds, 1) - target).pow(2).mean()
    loss = loss + 0.001 * 0.5 * sum(p.pow(2).sum() for p in model.parameters())
    loss.backward()
    nn.utils.clip_grad_norm_(model.parameters(), 5.0)
    opt.step()


def engine_iteration(model, opt, window, t_out, **hand_written):
    loss = model.loss(window, t_out, **hand_written)
    opt.zero_grad(set_to_none=True)
    loss.backward()
    nn.utils.clip_grad_norm_(model.parameters(), model.config.clip)
    opt.step()


def skelnet_cases(t: int, b: int) -> dict:
    naive = NaiveSkelNet()
    opt = torch.optim.SGD(naive.parameters(), lr=0.01)
    stacked = {k: StackedSkelNet(VARIANTS["skelnet"], "h36m", k,
                                 [torch.Generator().manual_seed(i) for i in range(k)]) for k in (1, 15)}
    auto = StackedSkelNet(VARIANTS["skelnet"], "h36m", 15, [torch.Generator().manual_seed(i) for i in range(15)])
    official = VARIANTS["skelnet"]
    sgd = ClippedSGD(official.lr, official.clip, official.l2)
    return {
        "naive": (1, lambda: naive_iteration(naive, opt, torch.randn(b, 54), torch.randn(b, t, 54))),
        "autograd": (15, lambda: auto.autograd_step(torch.randn(15, b, 50, 54), torch.randn(15, b, t, 54), sgd)),
        "K=1": (1, lambda: stacked[1].sgd_step(torch.randn(1, b, 50, 54), torch.randn(1, b, t, 54), sgd)),
        "K=15": (15, lambda: stacked[15].sgd_step(torch.randn(15, b, 50, 54), torch.randn(15, b, t, 54), sgd)),
    }


def crnn_cases(t: int, b: int) -> dict:
    cases = {}
    for name, variant, lockstep in (("naive", "crnn", False), ("lockstep", "crnn", True),
                                    ("bf16", "crnn_bf16", True)):
        model = CRNN(CRNN_VARIANTS[variant], 54, torch.Generator().manual_seed(0)).train()
        opt, _ = model.configure_optimizer()
        cases[name] = (1, lambda m=model, o=opt, ls=lockstep:
                       engine_iteration(m, o, torch.randn(b, 10 + t, 54), t, hand_written=ls))
    return cases


def rrnn_cases(t: int, b: int) -> dict:
    cases = {}
    for name, variant, fast in (("naive", "rrnn", False), ("library", "rrnn", True),
                                ("bf16", "rrnn_bf16", True)):
        model = RRNN(RRNN_VARIANTS[variant], 54, torch.Generator().manual_seed(0))
        opt, _ = model.configure_optimizer()
        cases[name] = (1, lambda m=model, o=opt, f=fast:
                       engine_iteration(m, o, torch.randn(b, 50 + t, 54), t, hand_written=f))
    return cases


def css_cases(t: int, b: int) -> dict:
    from skelrepro.data.specs import get_spec
    actions = get_spec("h36m").actions

    def draw():
        return torch.randn(b, 75, 54), [actions[i % len(actions)] for i in range(b)]
    cases = {}
    for name, variant in (("denormals", "css"), ("gan", "css"), ("no_gan", "css_no_gan")):
        model = CSS(CSS_VARIANTS[variant], 54, actions, PADDING["h36m"], torch.Generator().manual_seed(0))
        opt, _ = model.configure_optimizer()
        g = torch.Generator().manual_seed(1)
        if name == "denormals":  # the two updates without the flush
            cases[name] = (1, lambda m=model, o=opt: (m.d_step(*m._batch(draw), o, g), m.g_step(*m._batch(draw), o, g)))
        else:
            cases[name] = (1, lambda m=model, o=opt: m.train_step(draw, 25, o, g))
    return cases


def merging_cases(t: int, b: int) -> dict:
    upstream = (forecast(StackedSkelNet(VARIANTS["long_prior"], "h36m", 1, [torch.Generator().manual_seed(0)])),
                forecast(CRNN(CRNN_VARIANTS["crnn"], 54, torch.Generator().manual_seed(1))))
    model = Merging(MERGING_VARIANTS["merging"], t, 54, torch.Generator().manual_seed(2), upstream)
    opt, _ = model.configure_optimizer()
    draw = lambda: (torch.randn(b, 10 + t, 54), [])  # noqa: E731
    return {"library": (1, lambda: model.train_step(draw, t, opt, None))}


def generic_cases(family: str):
    """A family without cases of its own here: its first variant's ``train_step`` on random
    H3.6M windows, as the loop draws them for a run that trains alone."""
    def cases(t: int, b: int) -> dict:
        f = get_family(family)
        model = f.model(next(iter(f.variants)), "h36m", t).train()
        opt, _ = model.configure_optimizer()
        actions, gen = [get_spec("h36m").actions[0]] * b, torch.Generator().manual_seed(0)
        draw = lambda: (torch.randn(b, model.config.observed + t, dims("h36m")), actions)  # noqa: E731
        return {"library": (1, lambda: model.train_step(draw, t, opt, gen))}
    return cases


# the case that is the library's own training step, per family with cases of its own
CASES = {"skelnet": (skelnet_cases, "K=15"), "crnn": (crnn_cases, "lockstep"),
         "rrnn": (rrnn_cases, "library"), "css": (css_cases, "gan"),
         "merging": (merging_cases, "library")}


def library(family: str):
    """(cases, the library's case) of a registered family."""
    get_family(family)  # refuses an unknown name
    return CASES.get(family, (generic_cases(family), "library"))


def measure(cases: dict, seconds: float, rounds: int) -> tuple[dict, dict]:
    samples = {name: [] for name in cases}
    for _ in range(rounds):
        for name, (k, fn) in cases.items():
            fn()  # warm-up
            n, start = 0, time.perf_counter()
            while time.perf_counter() - start < seconds:
                fn()
                n += 1
            samples[name].append((time.perf_counter() - start) / n * 1000 / k)
    return {name: statistics.median(v) for name, v in samples.items()}, samples


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def save_speeds(seconds: float, rounds: int, note: str) -> None:
    """Every family's library step at T = 10 and 25 (CSS predicts 25 frames whatever the
    horizon), one thread, batch 16: the speeds ``train --plan`` estimates core-hours from."""
    ms = {}
    for family in FAMILIES:
        cases_of, name = library(family)
        for t in (10, 25):
            cases = cases_of(t, 16)
            med, _ = measure({name: cases[name]}, seconds, rounds)
            ms.setdefault(family, {})[str(t)] = round(med[name], 2)
            print(f"{family} T={t}: {med[name]:.2f} ms per model-iteration", flush=True)
    flags = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    machine = {"cpu": cpu_name(), "amx": " amx_bf16 " in flags, "torch": torch.__version__,
               "threads": 1, "note": note}
    SPEEDS.write_text(json.dumps({"machine": machine, "measured": time.strftime("%Y-%m-%d"),
                                  "ms_per_model_iteration": ms}, indent=2) + "\n")
    print(f"wrote {SPEEDS}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--t-out", type=int, default=25)
    parser.add_argument("--seconds", type=float, default=5.0, help="per case and round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--family", choices=tuple(FAMILIES), default="skelnet")
    parser.add_argument("--save", action="store_true", help=save_speeds.__doc__.split(":")[0])
    parser.add_argument("--note", default="", help="with --save: how the machine was loaded")
    args = parser.parse_args()
    set_threads(1)
    if args.save:
        save_speeds(args.seconds, args.rounds, args.note)
        return
    t, b = args.t_out, 16
    cases = library(args.family)[0](t, b)
    med, samples = measure(cases, args.seconds, args.rounds)
    print(f"{args.family}, T_out={t}, batch {b}, 1 thread, median of {args.rounds} interleaved rounds")
    for name, ms in med.items():
        print(f"  {name:>8}: {ms:7.2f} ms per model-iteration   (rounds: "
              + ", ".join(f"{s:.1f}" for s in samples[name]) + ")")
    if args.family == "css":
        print(f"  speed-up denormals / gan: {med['denormals'] / med['gan']:.2f}x;  "
              f"gan / no_gan: {med['gan'] / med['no_gan']:.2f}x")
        return
    if args.family not in ("skelnet", "crnn", "rrnn"):
        return
    if args.family != "skelnet":
        fast = "lockstep" if args.family == "crnn" else "library"
        print(f"  speed-up naive / {fast}: {med['naive'] / med[fast]:.2f}x"
              + (f";  naive / bf16: {med['naive'] / med['bf16']:.2f}x" if "bf16" in med else ""))
        return
    print(f"  speed-up naive / K=15: {med['naive'] / med['K=15']:.2f}x;  autograd / K=15: "
          f"{med['autograd'] / med['K=15']:.2f}x;  K=1 / K=15: {med['K=1'] / med['K=15']:.2f}x")


if __name__ == "__main__":
    main()
