"""Each Python example runs as a test (quick settings) and writes its figure."""

import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

EXAMPLES = REPO / "examples" / "python"


@pytest.mark.parametrize("script, args", [
    ("01_paper_simulation.py", ["--quick"]),
    ("02_store_learning_curves.py", ["--quick"]),
    ("03_design_study.py", ["--quick"]),
    ("04_coupled_axes.py", ["--quick"]),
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


def test_the_coupled_axes_learn_as_a_group_and_not_one_by_one():
    # The comparison example 04 prints, asserted (seeded): on the coupled plant the group is at
    # the noise floor from trial 1 on, while decentralised learning is still at 2.5 times it
    # after 11 trials; the group check at kappa = 1 shows rho = c = 0.8 for the decentralised
    # design and 0 for the group.
    sys.path.insert(0, str(EXAMPLES))
    try:
        import importlib
        ex = importlib.import_module("04_coupled_axes")
    finally:
        sys.path.pop(0)
    res = ex.run(200, 12)
    siso, group = res["decentralised (SISO per axis)"], res["group (MIMO)"]
    import ilc
    floor = np.sqrt(ilc.paper.r_n * 200)
    assert (group[0] > 20 * floor).all() and (group[1:] < 2 * floor).all()
    assert (siso[-1] > 2.5 * group[-1]).all() and (siso[-1] > 4 * floor).all()
    check = ex.check()
    assert check["decentralised"].rho == pytest.approx(ex.COUPLING, abs=0.01)
    assert check["group"].rho < 1e-9
