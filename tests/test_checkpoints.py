"""A damaged file in the run cache is recovered from or refused by name, never read as if
it were whole (the checkpoint skeleton both loops save and resume through)."""
from __future__ import annotations

import json

import pytest
import torch

from skelrepro.data.manifest import data_id
from skelrepro.experiments.evaldata import available, evaluate_runs
from skelrepro.training.checkpoints import DamagedFile, checkpoint_path, resume_iteration
from skelrepro.training.runs import RunConfig, run_dir, snapshot_path
from skelrepro.training.loop import TrainRequest
from skelrepro.training.scheduler import train_runs
from skelrepro.training.snapshots import load_snapshot

SKELNET = RunConfig("h36m", "walking", 10)
CRNN = RunConfig("h36m", "walking", 10, family="crnn", variant="crnn")


def _weights(run, did, it, cache):
    return torch.load(snapshot_path(run, did, it, cache))["state"]


@pytest.mark.slow
@pytest.mark.parametrize("run", [SKELNET, CRNN], ids=["stacked", "generic"])
@pytest.mark.parametrize("damage", [b"", b"PK\x03\x04 not a whole zip"], ids=["empty", "truncated"])
def test_a_damaged_checkpoint_is_set_aside_and_the_run_ends_with_the_same_weights(
        run, damage, synthetic_root, tmp_path, capsys):
    did = data_id(synthetic_root)
    clean, hurt = tmp_path / "clean", tmp_path / "hurt"
    train_runs([run], TrainRequest(synthetic_root, did, 6, cache=clean, progress=False))
    train_runs([run], TrainRequest(synthetic_root, did, 3, cache=hurt, progress=False))  # checkpointed at 3
    checkpoint_path(run, did, hurt).write_bytes(damage)
    assert resume_iteration(run, did, hurt) == 0  # planned as a fresh start
    train_runs([run], TrainRequest(synthetic_root, did, 6, cache=hurt, progress=False))
    err = capsys.readouterr().err
    assert "checkpoint.pt: damaged checkpoint of" in err and "set aside" in err
    assert (run_dir(run, did, hurt) / "checkpoint.pt.damaged").read_bytes() == damage
    a, b = _weights(run, did, 6, clean), _weights(run, did, 6, hurt)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_damaged_snapshot_is_refused_with_the_run_the_file_and_the_fix(synthetic_root, tmp_path, monkeypatch):
    monkeypatch.setenv("SKELREPRO_CACHE", str(tmp_path))
    did = data_id(synthetic_root)
    train_runs([SKELNET], TrainRequest(synthetic_root, did, 4, progress=False))
    path = snapshot_path(SKELNET, did, 4)
    path.write_bytes(path.read_bytes()[:100])  # truncated
    with pytest.raises(DamagedFile) as info:
        evaluate_runs([SKELNET], synthetic_root, available(synthetic_root), 4, "srnn8")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: damaged snapshot (iteration 4) of {SKELNET.label()}")
    assert f"delete the run folder {path.parent}" in message and "python -m skelrepro train" in message
    path.write_bytes(b"")  # empty
    with pytest.raises(DamagedFile, match="damaged snapshot"):
        load_snapshot(SKELNET, did, 4)


@pytest.mark.slow
def test_a_damaged_config_file_is_written_anew(synthetic_root, tmp_path):
    did = data_id(synthetic_root)
    train_runs([CRNN], TrainRequest(synthetic_root, did, 2, cache=tmp_path, progress=False))
    config = run_dir(CRNN, did, tmp_path) / "config.json"
    config.write_text('{"key": ')
    train_runs([CRNN], TrainRequest(synthetic_root, did, 4, cache=tmp_path, progress=False))
    assert json.loads(config.read_text())["key"] == CRNN.key(did)
