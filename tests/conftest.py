"""Shared fixtures: the synthetic dataset (always) and the real one (when present)."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch

from skelrepro.data.synthetic import write_synthetic

REAL_DATA = Path(__file__).resolve().parents[2] / "shared" / "data"

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def synthetic_root(tmp_path_factory) -> Path:
    return write_synthetic(tmp_path_factory.mktemp("synthetic") / "data", seed=0)


@pytest.fixture
def synthetic_copy(synthetic_root, tmp_path) -> Path:
    """A private copy the test may damage."""
    return Path(shutil.copytree(synthetic_root, tmp_path / "data"))


@pytest.fixture(scope="session")
def real_root() -> Path:
    if not (REAL_DATA / "h3.6m").is_dir():
        pytest.skip(f"real data not found at {REAL_DATA} (tests on the real datasets are skipped)")
    return REAL_DATA


@pytest.fixture
def same_gradients():
    """check(model, fast, reference): the two loss closures give the same loss and the same
    (non-zero) gradient of every parameter (float64 tolerances)."""
    def check(model, fast, reference):
        results = []
        for loss_fn in (fast, reference):
            model.zero_grad()
            loss = loss_fn()
            loss.backward()
            results.append((loss.item(), {n: p.grad.clone() for n, p in model.named_parameters()}))
        (fast_loss, fast_grads), (ref_loss, ref_grads) = results
        assert fast_loss == pytest.approx(ref_loss, rel=1e-12)
        for name, ref in ref_grads.items():
            assert ref.abs().max() > 0, name
            torch.testing.assert_close(fast_grads[name], ref, rtol=1e-10, atol=1e-12, msg=name)
    return check


@pytest.fixture
def close_in_bf16():
    """check(build, loss_of): the bf16 model's loss and gradients differ from the fp32
    model's (bf16 did run) but only by bfloat16 rounding. ``build(bf16)`` -> model,
    ``loss_of(model)`` -> its loss."""
    def check(build, loss_of):
        results = {}
        for bf16 in (False, True):
            model = build(bf16)
            loss = loss_of(model)
            loss.backward()
            results[bf16] = (loss.item(), {n: p.grad.clone() for n, p in model.named_parameters()})
        (l32, g32), (l16, g16) = results[False], results[True]
        assert l16 != l32 and l16 == pytest.approx(l32, rel=1e-2)
        for name, ref in g32.items():
            assert not torch.equal(g16[name], ref), name
            cos = torch.nn.functional.cosine_similarity(g16[name].flatten(), ref.flatten(), dim=0)
            assert cos > 0.999, (name, cos.item())
    return check
