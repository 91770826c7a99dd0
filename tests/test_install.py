"""A non-editable install runs: the configs and the table sweeper ship inside the wheel."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import site
import sys
import venv

import pytest

from support import REPO

pytestmark = pytest.mark.slow  # end-to-end: each test starts several processes


@pytest.mark.skipif(importlib.util.find_spec("setuptools") is None, reason="building a wheel needs setuptools")
def test_wheel_installed_elsewhere_runs_the_console_script(tiny_data, tmp_path):
    # setuptools builds in the source's build/: a copy of the source, so the checkout stays clean.
    source = tmp_path / "source"
    left_out = {".git", "runs", "reports", "tests", "build"}
    shutil.copytree(REPO, source, symlinks=True, ignore=lambda folder, names: [
        n for n in names if (folder == str(REPO) and n in left_out) or n.endswith(".egg-info") or n == "__pycache__"])
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", str(source),
                    "-w", str(wheels)], check=True, capture_output=True, timeout=300)
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    # torch & co. from the running environment, whether it is a venv or the system Python: its
    # site folders as a .pth line (system_site_packages would give a venv's base interpreter's).
    # The folders' own .pth files are not read, so the checkout's editable install stays out.
    own_site = next((env_dir / "lib").glob("python*/site-packages"))
    (own_site / "running_environment.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", "--force-reinstall",
                    str(next(wheels.glob("*.whl")))], check=True, capture_output=True, timeout=300)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    script = env_dir / "bin" / "ablate"
    found = subprocess.run([str(python), "-c", "import ablate, ablate.core.config as c; print(ablate.__file__, c.CONF_DIR)"],
                           cwd=elsewhere, capture_output=True, text=True, env=env, check=True).stdout
    assert str(env_dir) in found and str(REPO) not in found  # the installed copy, not the checkout
    overview = subprocess.run([str(script), "--help"], cwd=elsewhere, capture_output=True, text=True, env=env).stdout
    assert overview.startswith("usage: ablate [SUBCOMMAND]") and "  predict " in overview and "  runs " in overview
    help_text = subprocess.run([str(script), "train", "--help"], cwd=elsewhere, capture_output=True, text=True, env=env).stdout
    assert help_text.startswith("ablate: reproduce, ablate and extend") and "table: table1, table2" in help_text
    result = subprocess.run([str(script), "-m", "+table=table1", "table.seeds=[0]", "budget=smoke", *tiny_data,
                             "+experiment=pca", "hydra.sweep.dir=runs"],
                            cwd=elsewhere, capture_output=True, text=True, env=env, timeout=600)
    assert result.returncode != 0 and "experiment is set by the table's column" in result.stderr
    result = subprocess.run([str(script), "+experiment=pca", "budget=smoke", *tiny_data, "hydra.run.dir=run"],
                            cwd=elsewhere, capture_output=True, text=True, env=env, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (elsewhere / "run" / "summary.json").is_file()
