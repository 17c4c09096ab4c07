"""The consistency check of a results folder finds each kind of inconsistency."""
import json

import nbformat
import pytest

from skelrepro.reporting.audit import audit
from skelrepro.reporting.provenance import REPO

PROV = {"commit": "abc", "dirty": False, "code_versions": {"skelnet": 2}, "data": "manifest-1",
        "profile": "cpu", "data_path": "../shared/data"}


def _notebook(path, code, injected=None):
    nb = nbformat.v4.new_notebook()
    if injected is not None:
        nb.cells.append(nbformat.v4.new_code_cell(injected, metadata={"tags": ["injected-parameters"]}))
    nb.cells += [nbformat.v4.new_markdown_cell("text"), nbformat.v4.new_code_cell(code)]
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def _folder(tmp_path, **changes):
    out, sources = tmp_path / "results", tmp_path / "notebooks"
    (out / "tables").mkdir(parents=True)
    for name in ("table1a", "table3"):
        prov = {**PROV, **changes.get(name, {})}
        (out / "tables" / f"{name}.provenance.json").write_text(json.dumps(prov))
        (out / "tables" / f"{name}.csv").write_text("a,b\n1,2\n")
    _notebook(sources / "02_skelnet.ipynb", "x = 1")
    _notebook(out / "executed" / "02_skelnet.ipynb", changes.get("code", "x = 1"), injected="profile = 'cpu'")
    (out / "executed" / "run_times.csv").write_text(
        "notebook,seconds,profile,commit,machine,finished\n"
        f"02_skelnet,61.0,cpu,{changes.get('timed_on', 'abc')},x86_64 2 cpus,2026-12-18T12:00:00Z\n")
    return out, sources


def test_one_clean_regeneration_passes(tmp_path):
    out, sources = _folder(tmp_path)
    assert audit(out, sources, forbidden=["/home/someone"]) == []


def test_provenance_that_disagrees_or_is_dirty_or_incomplete_fails(tmp_path):
    out, sources = _folder(tmp_path, table3={"code_versions": {"skelnet": 1}, "dirty": True})
    found = audit(out, sources, forbidden=[])
    assert any("disagrees on code_versions" in p for p in found)
    assert any(p.startswith("table3.provenance.json: not known to be made from committed") for p in found)
    out, sources = _folder(tmp_path / "b", table1a={"profile": None})
    assert any("table1a.provenance.json: records no profile" in p for p in audit(out, sources, forbidden=[]))


def test_an_absolute_path_anywhere_fails(tmp_path):
    out, sources = _folder(tmp_path)
    (out / "tables" / "table1a.md").write_text("data from /home/someone/data/h36m, fine otherwise\n")
    (out / "tables" / "other.md").write_text("/home/someonelse is another folder\n")
    found = audit(out, sources, forbidden=["/home/someone"])
    assert found == ["tables/table1a.md: names the absolute path /home/someone"]


def test_an_executed_notebook_whose_code_differs_from_its_source_fails(tmp_path):
    out, sources = _folder(tmp_path, code="x = 2")
    assert audit(out, sources, forbidden=[]) == [
        "executed/02_skelnet.ipynb: its code differs from notebooks/02_skelnet.ipynb"]


def test_run_times_must_cover_every_notebook_and_come_from_the_same_commit(tmp_path):
    out, sources = _folder(tmp_path, timed_on="older")
    assert audit(out, sources, forbidden=[]) == [
        "executed/run_times.csv: times from commits no table was made on: older"]
    _notebook(out / "executed" / "01_data.ipynb", "x = 1")
    _notebook(sources / "01_data.ipynb", "x = 1")
    assert "executed/run_times.csv: no time for 01_data" in audit(out, sources, forbidden=[])
    good = (out / "tables" / "table3.provenance.json").read_text()
    (out / "tables" / "table3.provenance.json").write_text("[1, 2]")  # not an object: reported, no crash
    (out / "executed" / "run_times.csv").write_bytes(b"\xff\xfe\x00garbage")
    found = audit(out, sources, forbidden=[])
    assert "table3.provenance.json: not a JSON object" in found
    assert any(p.startswith("executed/run_times.csv: unreadable") for p in found)
    (out / "tables" / "table3.provenance.json").write_text(good)
    (out / "executed" / "run_times.csv").write_text("garbage\n1\n")
    assert "executed/run_times.csv: no notebook and commit columns" in audit(out, sources, forbidden=[])[0]
    (out / "executed" / "run_times.csv").unlink()
    assert "executed/run_times.csv: missing" in audit(out, sources, forbidden=[])[0]


def test_the_committed_results_are_one_clean_regeneration():
    """What a reader trusts: results/ as committed, every check above at once."""
    if not (REPO / "results" / "tables" / "claims.csv").is_file():
        pytest.skip("results/ predates the cpu regeneration that writes claims.csv (issue 18); "
                    "`python -m skelrepro.reporting.audit results` lists what it will replace")
    assert audit(REPO / "results") == []


def test_a_missing_or_empty_folder_is_no_clean_regeneration(tmp_path):
    assert audit(tmp_path / "nowhere") == [f"{tmp_path / 'nowhere'}: no such folder"]
    (tmp_path / "results" / "tables").mkdir(parents=True)
    assert "no tables/*.provenance.json" in audit(tmp_path / "results")[0]


def test_the_command_fails_on_a_folder_it_cannot_check_and_has_help(tmp_path, capsys):
    from skelrepro.reporting.audit import main
    assert main([str(tmp_path / "nowhere")]) == 1
    assert "no such folder" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "results folder" in capsys.readouterr().out
