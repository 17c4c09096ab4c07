"""Loaders, statistics, the data check and the synthetic generator."""
import gzip

import numpy as np
import pytest

from skelrepro.__main__ import main as cli
from skelrepro.data.check import check_folder
from skelrepro.data.dataset import load, load_sequence
from skelrepro.data.io import DataError
from skelrepro.data.manifest import data_id
from skelrepro.data.parts import get_partition
from skelrepro.data.specs import CMU, H36M
from skelrepro.data.synthetic import write_synthetic
from skelrepro.experiments.evaldata import available


@pytest.mark.parametrize("spec,dim", [(H36M, 54), (CMU, 70)])
def test_used_dims_and_round_trip(synthetic_root, spec, dim):
    data = load(spec, synthetic_root, "walking")
    assert data.dim == dim and tuple(data.used) == spec.used_dims
    raw = next(iter(data.test.values()))[:30]
    back = data.unnormalize(data.normalize(raw))
    np.testing.assert_allclose(back, raw, atol=1e-12)  # unused columns are exactly constant
    assert np.all(data.std[data.used] >= 1e-4) and np.all(data.std[np.setdiff1d(np.arange(spec.n_cols), data.used)] == 1.0)


def test_subsampling_and_split(synthetic_root):
    data = load(H36M, synthetic_root, "eating")
    assert sorted({k[0] for k in data.train}) == sorted(H36M.train_groups)
    assert list(data.test) == [("S5", "eating", 1), ("S5", "eating", 2)]
    full = np.loadtxt(synthetic_root / "h3.6m/dataset/S5/eating_1.txt.gz", delimiter=",")
    np.testing.assert_allclose(data.test[("S5", "eating", 1)], full[::2])


def test_stats_per_action_vs_pooled(synthetic_root):
    a = load(H36M, synthetic_root, "walking", stats="per_action")
    b = load(H36M, synthetic_root, "walking", stats="pooled")
    assert not np.allclose(a.mean, b.mean)
    assert list(a.train) == list(b.train)  # pooling changes the statistics, not the training set


def test_bad_requests(synthetic_root, tmp_path):
    with pytest.raises(DataError, match="unknown Human3.6M action 'running'"):
        load(H36M, synthetic_root, "running")
    with pytest.raises(DataError, match="data folder not found"):
        load(H36M, tmp_path / "nowhere", "walking")
    with pytest.raises(DataError, match="no Human3.6M layout"):
        load(H36M, tmp_path, "walking")
    with pytest.raises(DataError, match="unknown Human3.6M subject/split 'S3'"):
        load_sequence(H36M, synthetic_root, "S3", "walking", 1)
    with pytest.raises(DataError, match="unknown stats mode"):
        load(H36M, synthetic_root, "walking", stats="global")


def test_missing_test_file_is_an_error_for_evaluation(synthetic_copy):
    (synthetic_copy / "h3.6m/dataset/S5/walking_2.txt.gz").unlink()
    with pytest.raises(DataError, match=r"S5/walking_2.*missing test file.*cannot be evaluated"):
        load(H36M, synthetic_copy, "walking")
    data = load(H36M, synthetic_copy, "walking", require_test=False)
    assert ("S5", "walking", 2) not in data.test


def test_missing_training_file_is_recorded(synthetic_copy):
    (synthetic_copy / "h3.6m/dataset/S7/eating_1.txt.gz").unlink()
    data = load(H36M, synthetic_copy, "eating")
    assert len(data.train) == 11 and any("S7/eating_1" in str(p) for p in data.missing)


def test_corrupt_file_in_folder_names_it(synthetic_copy):
    path = synthetic_copy / "cmu_mocap/test/soccer/soccer_1.txt"
    path.write_text(path.read_text().replace(",", ";", 1))
    with pytest.raises(DataError, match="soccer_1.txt: line 1 has"):
        load(CMU, synthetic_copy, "soccer")


def test_check_reports_missing_but_fails_on_corrupt(synthetic_copy, capsys):
    (synthetic_copy / "h3.6m/dataset/S5/smoking_1.txt.gz").unlink()
    assert cli(["data", "check", str(synthetic_copy)]) == 0
    out = capsys.readouterr().out
    assert "smoking            NOT evaluable" in out and "S5/smoking_1" in out
    report = {r.spec.name: r for r in check_folder(synthetic_copy)}
    assert "smoking" not in report["h36m"].evaluable and "walking" in report["h36m"].evaluable

    gz = synthetic_copy / "h3.6m/dataset/S1/walking_1.txt.gz"
    gz.write_bytes(gzip.compress(b"1,2,3\n"))
    assert cli(["data", "check", str(synthetic_copy)]) == 1
    assert "S1/walking_1.txt.gz: line 1 has 3 values, expected 99" in capsys.readouterr().out


def test_check_detects_checksum_mismatch(synthetic_copy, capsys):
    path = synthetic_copy / "cmu_mocap/test/walking/walking_1.txt"
    path.write_text(path.read_text().replace("0", "1", 1))
    assert cli(["data", "check", str(synthetic_copy)]) == 1
    assert "checksum differs from the manifest" in capsys.readouterr().out


def test_check_wrong_path(tmp_path, capsys):
    assert cli(["data", "check", str(tmp_path / "missing")]) == 2
    assert "data folder not found" in capsys.readouterr().err


def test_synthetic_is_deterministic_and_atomic(tmp_path, synthetic_root):
    again = write_synthetic(tmp_path / "again", seed=0)
    assert data_id(again) == data_id(synthetic_root)
    other = write_synthetic(tmp_path / "other", seed=1)
    assert data_id(other) != data_id(synthetic_root)
    assert not list(tmp_path.glob(".synthetic-*"))  # no temporary folder left behind


def test_synthetic_motion_differs_by_part(synthetic_root):
    """Walking moves the legs most, eating the right arm: the per-part structure is real."""
    part = get_partition("h36m", "five")
    spread = {}
    for action in ("walking", "eating"):
        d = load(H36M, synthetic_root, action)
        x = d.normalize(d.test[("S5", action, 1)]) * d.std[d.used]  # back to radians
        motion = np.abs(np.diff(x, axis=0)).mean(axis=0)
        spread[action] = {n: motion[[i for i in g if i >= 6]].mean()  # rotations, not the root
                          for n, g in zip(part.names, part.groups)}
    assert max(spread["walking"], key=spread["walking"].get) in ("right_leg", "left_leg")
    assert max(spread["eating"], key=spread["eating"].get) == "right_arm"


@pytest.mark.realdata
def test_real_data_used_dims(real_root):
    for spec, action in ((H36M, "walking"), (CMU, "walking")):
        assert tuple(load(spec, real_root, action).used) == spec.used_dims


def test_check_refuses_what_the_notebooks_would(synthetic_copy, capsys):
    """A too-short test file makes its action not evaluable, with the reason, before any
    notebook tries its windows; differing .txt/.txt.gz copies are an error naming both."""
    short = synthetic_copy / "h3.6m/dataset/S5/eating_2.txt.gz"
    rows = gzip.decompress(short.read_bytes()).decode().splitlines()[:300]  # 150 frames at 25 fps
    short.write_bytes(gzip.compress(("\n".join(rows) + "\n").encode()))
    (synthetic_copy / "MANIFEST.tsv").unlink()  # (its checksum would flag the file too)
    assert cli(["data", "check", str(synthetic_copy)]) == 0  # not evaluable is not an error
    out = capsys.readouterr().out
    assert "eating             NOT evaluable (test file too short: S5/eating_2 has 150 frames" in out
    assert "eating" not in available(synthetic_copy)["h36m"]
    assert "eating" not in {r.spec.name: r for r in check_folder(synthetic_copy)}["h36m"].evaluable

    plain = synthetic_copy / "h3.6m/dataset/S5/walking_1.txt"
    gz = plain.with_name("walking_1.txt.gz")
    plain.write_text(gzip.decompress(gz.read_bytes()).decode().replace("0", "1", 1))
    assert cli(["data", "check", str(synthetic_copy)]) == 1
    assert "two files for one sequence with different contents" in capsys.readouterr().out
    with pytest.raises(DataError, match="walking_1.txt and"):
        load(H36M, synthetic_copy, "walking")
    with pytest.raises(DataError, match="walking_1.txt and"):  # not a silently dropped dataset
        available(synthetic_copy)


def test_check_refuses_a_copy_where_other_dims_vary_as_loading_would(synthetic_copy, capsys):
    """A training file in which a column that never moves in the standard release varies:
    loading refuses such a copy, so the check refuses it first, naming the statistics set."""
    path = synthetic_copy / "h3.6m/dataset/S1/walking_1.txt.gz"
    rows = [line.split(",") for line in gzip.decompress(path.read_bytes()).decode().splitlines()]
    still = next(c for c in range(len(rows[0])) if c not in H36M.used_dims and c >= 6)
    for i, row in enumerate(rows):
        row[still] = f"{0.01 * (i % 7):.6f}"
    path.write_bytes(gzip.compress(("\n".join(",".join(r) for r in rows) + "\n").encode()))
    (synthetic_copy / "MANIFEST.tsv").unlink()
    with pytest.raises(DataError, match="dims vary in the training data"):
        load(H36M, synthetic_copy, "walking")
    assert cli(["data", "check", str(synthetic_copy)]) == 1
    out = capsys.readouterr().out
    assert "dims vary in the training data of walking, the standard" in out
    assert "every action (pooled)" in out
