"""The papermill runner writes tables with provenance and fails loudly."""
import json
import re

import pandas as pd
import pytest

from skelrepro.data.io import DataError
from skelrepro.store.record import StoreError
from skelrepro.experiments.context import context
from skelrepro.reporting.provenance import REPO
from skelrepro.reproduce import main, read_times, record_time, run
from skelrepro.models.registry import FAMILIES


@pytest.mark.slow
def test_runner_writes_tables_with_provenance(tmp_path, synthetic_root):
    out = tmp_path / "results"
    run("smoke", str(synthetic_root), out, notebooks=["01"])
    assert (out / "executed/01_data.ipynb").is_file()
    table = pd.read_csv(out / "tables/zero_velocity.csv")
    assert {"dataset", "protocol", "method", "action", "metric", "value", "paper_published", "paper_our_actions", "delta"} <= set(table)
    assert set(table["protocol"]) == {"srnn8", "win256"}
    assert table[["paper_published", "paper_our_actions"]].isna().all().all()  # synthetic data: no published number applies
    prov = json.loads((out / "tables/zero_velocity.provenance.json").read_text())
    assert prov["profile"] == "smoke" and prov["data"].startswith("synthetic manifest-")
    assert prov["commit"] and prov["wall_s"] >= 0
    assert prov["data_path"] == "synthetic"
    assert prov["code_versions"] == {n: f.code_version for n, f in FAMILIES.items()}
    times = pd.read_csv(out / "executed/run_times.csv", dtype={"commit": str})  # a hash can be all digits
    assert list(times["notebook"]) == ["01_data"] and times["seconds"].iloc[0] > 0
    assert times["commit"].iloc[0] == prov["commit"] and times["profile"].iloc[0] == "smoke"


@pytest.mark.slow
def test_notebooks_run_from_the_store_alone(tmp_path, synthetic_root):
    """01 with the data writes its tables and the store's reference files; 01 and 06 then run
    without it: the cells that read the files run on the synthetic data instead and say so,
    the zero-velocity table is the same, and 06 builds the ledger."""
    out = tmp_path / "results"
    run("smoke", str(synthetic_root), out, notebooks=["01"])
    with_data = (out / "tables/zero_velocity.csv").read_text()
    assert main(["--profile", "smoke", "--no-data", "--out", str(out), "--notebooks", "01", "06"]) == 0
    text = (out / "executed/01_data.ipynb").read_text()
    assert "without the data: the folder check runs on the synthetic data instead" in text
    assert "without the data: loading one action runs on the synthetic data instead" in text
    assert "skipped without the data" not in text  # 01 reads no model's predictions
    assert (out / "tables/zero_velocity.csv").read_text() == with_data
    assert (out / "tables/claims.csv").is_file() and (out / "executed/06_summary.ipynb").is_file()


@pytest.mark.slow
def test_recorded_paths_are_relative_to_the_repository(tmp_path, synthetic_root):
    """Executed notebooks and provenance carry no absolute path of the machine that ran them."""
    out = tmp_path / "results"
    run("smoke", str(synthetic_root), str(out), notebooks=["01"])
    prov = json.loads((out / "tables/zero_velocity.provenance.json").read_text())
    assert not prov["data_path"].startswith("/")
    text = (out / "executed/01_data.ipynb").read_text()
    for folder in (synthetic_root, out):  # recorded as ../..-relative paths, never absolute
        assert re.search(r"(?<!\.\.)" + re.escape(str(folder)), text) is None, folder
    assert "../" in text
    assert str(REPO) not in text  # papermill's input/output paths and the figures' too


def test_real_profiles_need_a_data_folder(tmp_path, capsys):
    # without the data, a real profile reads the store's description of it: none here
    with pytest.raises(StoreError, match=r"reference: .* holds none; needs the data: run this notebook with --data"):
        context("cpu", None, out_dir=str(tmp_path / "no_store"))
    assert main(["--profile", "cpu", "--data", str(tmp_path / "nope")]) == 2
    assert "data folder not found" in capsys.readouterr().err
    assert main(["--profile", "fast"]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["--profile", "cpu", "--data", str(tmp_path / "empty")]) == 2
    assert "no evaluable Human3.6M or CMU action" in capsys.readouterr().err


def test_run_times_keep_one_row_per_notebook_and_refuse_a_damaged_file(tmp_path):
    path = tmp_path / "run_times.csv"
    times = record_time(read_times(path), path, "02_skelnet", 12.34, "cpu", "abc")
    times = record_time(times, path, "01_data", 5.0, "cpu", "abc")
    times = record_time(read_times(path), path, "02_skelnet", 20.0, "cpu", "def")  # re-run: replaced
    assert list(times["notebook"]) == ["01_data", "02_skelnet"]
    assert pd.read_csv(path)["seconds"].tolist() == [5.0, 20.0]
    assert pd.read_csv(path)["commit"].tolist() == ["abc", "def"]
    assert not list(tmp_path.glob("*.tmp"))
    path.write_text("not,a,timing\nfile\n")
    with pytest.raises(DataError, match=r"run_times.csv: columns .*expected"):
        read_times(path)
