"""The same verdict on another CPU (issue 26): round-off made to differ the way another machine
makes it, and the golden check's measures of the default dance still agree within the
tolerance the check uses.

Another CPU changes last bits: inputs perturbed by 1e-12 (the motion-capture positions, the
beat grid and tempo, the key-pose targets: :class:`dancebench.common.roundoff.RoundOff`), the
optimiser's sums taken in another order, and 1 or 2 BLAS threads. The optimised key-pose
angles do move under the first two (the eq. 16 solve stops early on a non-convex objective;
the closing note of issue 26 has the numbers), so what is asserted is the check's own
criterion: every measure of the dance within ``check``'s tolerance of the unperturbed run's.
The engines' measures under round-off are what ``baseline --spread`` stores
(tests/test_golden.py; the shipped baselines carry it).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from dancebench.common.roundoff import RoundOff
from dancebench.data import default_clip
from dancebench.run.baseline import check, extract
from dancebench.run.benchmark import MODES, run_benchmark
from dancebench.run.pipeline import DanceInputs, prepare_dance

INPUTS = DanceInputs(mocap=default_clip())


def dance_measures(**kwargs) -> dict:
    """The golden measures of the default dance that need no engine."""
    return extract(run_benchmark(INPUTS, [], MODES, **kwargs).metrics)


@pytest.fixture(scope="module")
def unperturbed():
    return dance_measures()


def disagreements(baseline: dict, current: dict) -> list:
    rows = check(baseline, current)
    assert len(rows) == len(baseline) >= 10
    return [r for r in rows if r.verdict != "ok"]


@pytest.mark.parametrize("seed", [1, 2])
def test_inputs_perturbed_by_1e_12_give_the_same_measures(unperturbed, seed):
    assert disagreements(unperturbed, dance_measures(roundoff=RoundOff(seed))) == []


def test_the_perturbation_reaches_the_dance():
    """Without this the test above would pass on a probe that perturbs nothing."""
    a = prepare_dance(INPUTS, with_table=False)
    b = prepare_dance(INPUTS, with_table=False, roundoff=RoundOff(1))
    assert a.meter.bpm != b.meter.bpm
    moved = max(np.abs(a.keyposes.points[k] - b.keyposes.points[k]).max()
                for k in a.keyposes.points)  # fmt: skip
    assert 0 < moved < 1e-10
    assert any(not np.array_equal(a.trajectory.angles[k], b.trajectory.angles[k])
               for k in a.trajectory.angles)  # fmt: skip


def test_the_objectives_sums_in_another_order_give_the_same_measures(unperturbed, monkeypatch):
    """The eq. 16 solve with its residuals (and Jacobian rows) reversed: the same problem,
    its sums taken in another order."""
    from dancebench.refine import optimise

    original = optimise._Problem._evaluate

    def reversed_rows(self, flat):
        residuals, jacobian = original(self, flat)
        return residuals[::-1].copy(), jacobian[::-1]

    monkeypatch.setattr(optimise._Problem, "_evaluate", reversed_rows)
    assert disagreements(unperturbed, dance_measures()) == []


_IN_A_PROCESS = """
import json, sys
import numpy as np
from dancebench.data import default_clip
from dancebench.run.baseline import extract
from dancebench.run.benchmark import MODES, run_benchmark
from dancebench.run.pipeline import DanceInputs
result = run_benchmark(DanceInputs(mocap=default_clip()), [], MODES)
np.save(sys.argv[1], result.series["q_commanded"])
print(json.dumps(extract(result.metrics)))
"""


@pytest.mark.slow  # a long run (see README: the slow set)
def test_one_and_two_threads_give_the_same_dance(tmp_path):
    runs = {}
    for threads in ("1", "2"):
        env = os.environ | {"OMP_NUM_THREADS": threads, "OPENBLAS_NUM_THREADS": threads}
        path = tmp_path / f"q{threads}.npy"
        done = subprocess.run([sys.executable, "-c", _IN_A_PROCESS, str(path)], env=env,
                              capture_output=True, text=True, check=True)  # fmt: skip
        runs[threads] = (json.loads(done.stdout.splitlines()[-1]), np.load(path))
    (one, q1), (two, q2) = runs["1"], runs["2"]
    assert disagreements(one, two) == []
    assert q1.shape == q2.shape and np.abs(q1 - q2).max() <= 1e-6
