"""Shared fixtures: where the built tools are. ctest sets ILC_CLI, ILC_PYTHON_REFERENCE and
ILC_EXAMPLE_MACHINE; run by hand, the defaults below look in the repository's build/ directory.
A missing tool fails the tests that need it: nothing is skipped silently."""

import os
import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
BUILD = REPO / "build"


def _tool(env, default):
    path = os.environ.get(env) or str(BUILD / default)
    if not os.access(path, os.X_OK):
        pytest.fail(f"{env}: {path} is not an executable, expected the built tool (build it or set {env})")
    return path


@pytest.fixture(scope="session")
def ilc_cli():
    return _tool("ILC_CLI", "apps/ilc/ilc")


@pytest.fixture(scope="session")
def reference_exe():
    return _tool("ILC_PYTHON_REFERENCE", "python/ilc_python_reference")


@pytest.fixture(scope="session")
def repo():
    return REPO


def run(args, **kw):
    """Runs a command, returning stdout; a non-zero exit fails with its stderr."""
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise AssertionError(f"{args} exited {p.returncode}: {p.stderr}")
    return p.stdout


def python():
    return sys.executable
