"""``pip install .`` gives a working library: the wheel carries the data, and the installed CLI finds them.

The wheel is built from a copy of the sources in ``tmp_path`` (setuptools writes ``build/`` and ``*.egg-info``
beside the sources it builds), so the test never writes into the tree. It is installed without dependencies
into a venv that sees this interpreter's packages (numpy), and the command line runs from a directory outside
the repository, with nothing of the checkout on the path.

Sources: thesis Table 4.4 via docs/METHOD.md §9 (2017 BMW i3, City net battery energy 166 Wh/mi).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "willans_core"
#: Where pyproject.toml maps the top-level assets/ folder inside the installed package.
INSTALLED_ASSETS = f"{PACKAGE}/assets_data"


def _run(cmd: list[str], cwd: Path, timeout: float = 180) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV"}}
    env["PYTHONNOUSERSITE"] = "1"
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _ignore(_dir: str, names: list[str]) -> set[str]:
    return {n for n in names if n in {"__pycache__", ".pytest_cache"} or n.endswith(".pyc")}


def _source_files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file() and not _ignore("", [p.name])}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("build")
    src = work / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for name in (PACKAGE, "assets"):
        shutil.copytree(ROOT / name, src / name, ignore=_ignore)
    dist = work / "dist"
    # No build isolation and no index: the build uses this interpreter's setuptools (requirements-dev.txt).
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index"]
    result = _run([*cmd, "--wheel-dir", str(dist), str(src)], cwd=work)
    assert result.returncode == 0, result.stdout + result.stderr
    (built,) = dist.glob("*.whl")
    return built


def test_wheel_holds_every_module_and_every_asset(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {f"{PACKAGE}/{rel}" for rel in _source_files(ROOT / PACKAGE)}
    missing = sorted(modules - names)
    # A subpackage left out of [tool.setuptools] packages shows up here.
    assert not missing, f"not in the wheel (add the subpackage to pyproject.toml): {missing}"
    assets = {f"{INSTALLED_ASSETS}/{rel}" for rel in _source_files(ROOT / "assets")}
    missing = sorted(assets - names)
    assert not missing, f"assets not in the wheel (see [tool.setuptools.package-data]): {missing}"
    # Only the library installs: the dashboard runs from the checkout.
    assert not [n for n in names if n.startswith(("ui/", "pages/", "app.py", "tests/"))]


def test_installed_cli_finds_its_data_outside_the_repository(wheel, tmp_path):
    venv = tmp_path / "venv"
    # System site packages supply numpy (and pip) without a download; the venv gets no pip of its own.
    result = _run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    python = venv / "bin" / "python"
    result = _run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)], cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = _run(
        [
            str(python),
            "-c",
            "import willans_core, willans_core.assets as a; print(willans_core.__file__); print(a.ASSETS_DIR)",
        ],
        cwd=elsewhere,
    )
    assert where.returncode == 0, where.stderr
    module_file, assets_dir = (Path(line) for line in where.stdout.splitlines())
    assert module_file.resolve().is_relative_to(venv.resolve()), module_file  # the installed copy, not the checkout
    assert assets_dir.name == "assets_data" and assets_dir.resolve().is_relative_to(venv.resolve()), assets_dir

    cli = [str(python), "-m", PACKAGE, "simulate", "--vehicle", "bmw-i3-2017", "--cycle", "udds", "--json"]
    result = _run(cli, cwd=elsewhere)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    # Thesis Table 4.4 via docs/METHOD.md §9: BMW i3 City net battery energy 166 Wh/mi, within 1 %.
    assert out["battery_wh_per_mi"]["net"] == pytest.approx(166, rel=0.01)
    # The catalogue (a data file of its own) is found too.
    result = _run([str(python), "-m", PACKAGE, "vehicles", "--search", "model 3 2019"], cwd=elsewhere)
    assert result.returncode == 0, result.stderr
    assert "Tesla Model 3" in result.stdout


def _requirements(path: Path) -> list[str]:
    lines = [line.split("#", 1)[0].strip() for line in path.read_text(encoding="utf-8").splitlines()]
    return [line for line in lines if line and not line.startswith("-r")]


def test_requirement_files_match_pyproject():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = project["optional-dependencies"]
    # requirements.txt installs what the app needs: the library's dependencies and the [app] extra.
    assert sorted(_requirements(ROOT / "requirements.txt")) == sorted(project["dependencies"] + extras["app"])
    # requirements-dev.txt adds the [dev] extra on top of requirements.txt.
    dev_text = (ROOT / "requirements-dev.txt").read_text(encoding="utf-8")
    assert "-r requirements.txt" in dev_text.splitlines()
    assert sorted(_requirements(ROOT / "requirements-dev.txt")) == sorted(extras["dev"])
