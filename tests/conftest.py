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
