"""The wheel installs only this project's import names (nothing generic in site-packages)."""

import os
import subprocess
import sys
import venv

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_wheel_installs_only_project_namespaces(tmp_path):
    wheels = tmp_path / "wheels"
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                            "-w", str(wheels), ROOT], capture_output=True, text=True)
    if built.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {built.stderr[-300:]}")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True, system_site_packages=False)
    python = env_dir / "bin" / "python"
    wheel = next(wheels.glob("*.whl"))
    subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", "-q", str(wheel)], check=True)
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    ours = sorted(n for n in os.listdir(site) if not n.startswith(("pip", "_distutils", "distutils", "setuptools",
                                                                   "pkg_resources", "__pycache__", "_virtualenv"))
                  and not n.endswith((".pth", ".dist-info")))
    assert ours == ["ronin_cli", "ronin_export", "ronin_training"], ours
    assert os.path.exists(os.path.join(site, "ronin_cli", "shipped_models", "__init__.py"))
