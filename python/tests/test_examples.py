"""Each Python example runs as a test (quick settings) and writes its figure."""

import os
import subprocess
import sys

import pytest

from conftest import REPO

EXAMPLES = REPO / "examples" / "python"


@pytest.mark.parametrize("script, args", [
    ("01_paper_simulation.py", ["--quick"]),
    ("02_store_learning_curves.py", ["--quick"]),
    ("03_design_study.py", ["--quick"]),
])
def test_example_runs_and_writes_its_figure(tmp_path, ilc_cli, script, args):
    import ilc
    package_dir = os.path.dirname(os.path.dirname(os.path.abspath(ilc.__file__)))
    env = dict(os.environ, MPLBACKEND="Agg", ILC_CLI=ilc_cli, PYTHONPATH=package_dir)
    p = subprocess.run([sys.executable, str(EXAMPLES / script), "--out", str(tmp_path), *args],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert p.returncode == 0, p.stderr
    png = tmp_path / script.replace(".py", ".png")
    assert f"wrote {png}" in p.stdout
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_the_paper_simulation_learns():
    # The comparison the figure shows, asserted: Algorithm 1 ends far below trial 0 and below the
    # fixed gain, which drifts up with the model error (Section V-D).
    sys.path.insert(0, str(EXAMPLES))
    try:
        import importlib
        ex = importlib.import_module("01_paper_simulation")
    finally:
        sys.path.pop(0)
    res = ex.run(200, 12)
    adaptive, fixed, traditional = (res[k] for k in res)
    assert adaptive[-1].true_norm_2 < 0.1 * adaptive[0].true_norm_2
    assert adaptive[-1].true_norm_2 < fixed[-1].true_norm_2
    assert traditional[-1].true_norm_2 < 0.1 * traditional[0].true_norm_2
    kappa = [r.report.kappa for r in adaptive]
    assert kappa[0] > 0.999 and all(a > b for a, b in zip(kappa, kappa[1:]))
