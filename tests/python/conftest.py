"""Shared fixtures of the Python suite (run by CTest: python_tests, python_tests_slow).

CTest sets PYTHONPATH to the build's python/ folder (so the module under test is this
build's, whatever a .pth points to) and FIZZY_EXE to the `fizzy` command of the same build.
"""
import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: end-to-end runs (ctest -L slow)")


@pytest.fixture(scope="session")
def fizzy_exe():
    exe = os.environ.get("FIZZY_EXE")
    if not exe or not os.path.exists(exe):
        pytest.fail("FIZZY_EXE must name the fizzy command of the build under test")
    return exe


@pytest.fixture(scope="session")
def run_cli(fizzy_exe):
    def run(*args, check=True):
        r = subprocess.run([fizzy_exe, *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"fizzy {' '.join(map(str, args))} exited {r.returncode}: {r.stderr}")
        return r
    return run


@pytest.fixture(scope="session")
def cli_json(run_cli):
    def run(*args):
        return json.loads(run_cli(*args).stdout)
    return run


@pytest.fixture(scope="session")
def fizzy_policy(run_cli, tmp_path_factory):
    """A small PPO policy on the Fizzy task (a few thousand steps: not good, but a real
    policy file as `fizzy train` writes it)."""
    out = tmp_path_factory.mktemp("ppo")
    run_cli("train", "--algorithm", "ppo", "--env", "fizzy", "--steps", 4096, "--envs", 4, "--seed", 1,
            "--threads", 1, "--no-plot", "--out", out / "run")
    return out / "run"
