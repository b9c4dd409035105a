"""The same campaign on a Dask LocalCluster gives the local run's records."""

import pytest

from specmon.sim.falsify import campaign_from_dict, run_campaign
from specmon.sim.falsify.execute import DaskExecutor, LocalExecutor

CAMPAIGN = {"parameters": {"dy": [-40, 40], "dh": [-40, 40], "noise.y": [0, 3]}, "method": "halton", "budget": 4,
            "fixed": {"seed": 2}}


def test_dask_local_cluster_equals_the_local_campaign(tmp_path):
    distributed = pytest.importorskip("distributed")
    c = campaign_from_dict(CAMPAIGN)
    local = LocalExecutor(2)
    try:
        ref = run_campaign(c, tmp_path / "local", local)
    finally:
        local.close()
    # threads in one process would share JSBSim's process-wide state: one worker, one thread
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
        ex = DaskExecutor(client=client)
        got = run_campaign(c, tmp_path / "dask", ex)
    assert got.executor.startswith("dask")
    assert len(got.records) == len(ref.records) == 4
    assert all(a.same_result(b) for a, b in zip(ref.records, got.records))
    assert sorted(got.counterexamples) == sorted(ref.counterexamples)
    for i in ref.counterexamples:
        assert got.counterexamples[i].read_bytes() == ref.counterexamples[i].read_bytes()


def test_the_command_runs_on_a_scheduler_address(tmp_path):
    import subprocess
    import sys

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=":0") as cluster:
        p = subprocess.run([sys.executable, "-m", "specmon", "falsify", "--param", "dy=-3:3", "--method", "corners",
                            "--budget", "2", "--scheduler", cluster.scheduler_address, "--out", str(tmp_path), "-q"],
                           capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr
    assert f"on dask {cluster.scheduler_address}" in p.stdout and "2 runs (2 flown" in p.stdout


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path):
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "specmon", "falsify", "--param", "dy=-5:5", "--budget", "1",
                        "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path), "-q"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--scheduler" in p.stderr and p.stderr.count("\n") == 1
