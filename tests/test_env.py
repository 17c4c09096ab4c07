"""environment.yml cannot be run here (no conda): check it statically against the pip pins."""
import re
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_environment_agrees_with_pip():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    pin = [l for l in (ROOT / "constraints-cpu.txt").read_text().splitlines() if l.startswith("torch==")]
    assert len(pin) == 1
    python = next(d for d in env["dependencies"] if isinstance(d, str) and d.startswith("python="))
    assert python == "python=" + pyproject["project"]["requires-python"].lstrip(">=")
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert pin[0] in pip and "-e .[test,cluster]" in pip


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(p) for p in re.match(r"[\d.]+", text).group(0).rstrip(".").split("."))


def test_torch_range_admits_the_pin_up_to_the_machines_cap():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    spec = next(d for d in pyproject["project"]["dependencies"] if d.startswith("torch"))
    lower = _version(re.search(r">=([\d.]+)", spec).group(1))
    upper = _version(re.search(r"<=([\d.]+)", spec).group(1))
    pin = next(l for l in (ROOT / "constraints-cpu.txt").read_text().splitlines() if l.startswith("torch=="))
    assert lower <= _version(pin.removeprefix("torch==")) <= upper, (spec, pin)
    assert upper <= (2, 14, 1)  # the newest torch the project's machines install


def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci/run").read_text()
    block = readme.split("## Setup and tests")[1].split("```bash")[1].split("```")[0]
    for line in filter(None, map(str.strip, block.splitlines())):
        assert line in ci, line


def test_binder_installs_the_pins_and_every_dependency():
    env = yaml.safe_load((ROOT / "binder" / "environment.yml").read_text())
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    pin = next(l for l in (ROOT / "constraints-cpu.txt").read_text().splitlines() if l.startswith("torch=="))
    python = next(d for d in env["dependencies"] if isinstance(d, str) and d.startswith("python="))
    assert python == "python=" + pyproject["project"]["requires-python"].lstrip(">=")
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert pin in pip
    names = {re.split(r"[<>=\[ ]", d)[0] for d in pyproject["project"]["dependencies"]}
    assert names <= {re.split(r"[<>=\[ ]", d)[0] for d in pip if not d.startswith("-")}, names
    post = (ROOT / "binder" / "postBuild").read_text()
    assert "pip install --no-deps -e ." in post and (ROOT / "binder" / "postBuild").stat().st_mode & 0o111
