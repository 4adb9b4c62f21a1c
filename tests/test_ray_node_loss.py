"""A sweep on Ray survives losing a worker node (issue 12, item 11): a real two-node Ray cluster
on this machine (``ray.cluster_utils.Cluster``), the second node killed mid-sweep."""

from __future__ import annotations

import json
import threading
import time

import pytest

from dancebench.cli import main
from dancebench.sweep.case import METRICS_FILE, case_state
from dancebench.sweep.config import sweep_definition

ray = pytest.importorskip("ray")
cluster_utils = pytest.importorskip("ray.cluster_utils")

SHORT = "cmu_05_03_modern_dance_cc"
SEEDS = "0-5"
OPTIONS = ["--clips", SHORT, "--seeds", SEEDS, "--mode", "dynamic", "--backends", "mujoco",
           "--executor", "ray", "--quiet"]  # fmt: skip


@pytest.mark.slow
def test_a_sweep_survives_losing_a_node(tmp_path, capsys):
    out = tmp_path / "sweep"
    cluster = cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    second = cluster.add_node(num_cpus=1)
    killed = threading.Event()

    def kill_second_node_mid_sweep():
        deadline = time.monotonic() + 300
        while not list(out.glob(f"*/*/{METRICS_FILE}")):  # both nodes are busy by now
            if time.monotonic() > deadline:
                return
            time.sleep(0.05)
        cluster.remove_node(second, allow_graceful=False)
        killed.set()

    try:
        ray.init(address=cluster.address, include_dashboard=False)
        cluster.wait_for_nodes()
        killer = threading.Thread(target=kill_second_node_mid_sweep, daemon=True)
        killer.start()
        code = main(["sweep", *OPTIONS, "--out", str(out)])
        killer.join(60)
        printed = capsys.readouterr().out
        assert killed.is_set(), "the second node was never killed"
        assert code == 0, printed
        assert "0 failed" in printed

        cases = sweep_definition(__import__("dancebench.cli").cli.build_parser().parse_args(
            ["sweep", *OPTIONS])).cases()  # fmt: skip
        assert len(cases) == 6
        for case in cases:  # every case once, complete, and no failure or partial left over
            folder = out / case.folder
            assert case_state(out, case) == "finished", case.folder
            assert not (folder / "error.json").exists()
            assert [p.name for p in folder.parent.iterdir() if p.name.startswith(".")] == []
            metrics = json.loads((folder / METRICS_FILE).read_text())
            assert metrics["backends"]["mujoco"]["status"] == "ok"

        assert main(["sweep", *OPTIONS, "--out", str(out)]) == 0
        assert "6 finished before, 0 ran, 0 failed" in capsys.readouterr().out
    finally:
        ray.shutdown()
        cluster.shutdown()
