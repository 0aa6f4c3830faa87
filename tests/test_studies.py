"""Design studies: a Monte Carlo run equals the levelling study's run of the same noise seed;
tables are the same bit for bit on the local executor, a thread pool and a two-worker Dask
LocalCluster, whatever the chunking; failed, diverged and stalled runs are rows; a sweep's rows
are the Monte Carlo's of each grid point. Short passes (``levelling.duration``) keep it quick."""

from __future__ import annotations

import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest
from excavator import config, sim, studies, trajectory
from excavator.errors import ConfigError
from excavator.study import at_controller_period, levelling_study

PAPER = config.load("paper", sets=["levelling.duration=2.0"])
REALISTIC = config.load("realistic", sets=["levelling.x_end=3.64", "levelling.duration=2.0"])


def _reproducible(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=["wall_time_s"])


@pytest.fixture(scope="module")
def cluster_client():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.mark.parametrize("controller", ["lqg-discrete", "lqi-discrete"])
def test_a_run_is_the_levelling_study_run_of_its_noise_seed(controller):
    mc = studies.monte_carlo(PAPER, 2, controller=controller, keep_series=True)
    assert list(mc.table["status"]) == ["ok", "ok"]
    for _, row in mc.table.iterrows():
        study = levelling_study(PAPER, seed=int(row["seed"]), controller=controller)
        for key, value in study.metrics["levelling_error_m"].items():
            assert row[key] == value, key
        for joint, fit in study.metrics["fit_percent"].items():
            assert row[f"fit_{joint}"] == fit
        np.testing.assert_array_equal(mc.series[int(row["index"])].tip, study.runs["main"].tip)
    assert mc.table["seed"].nunique() == 2


def test_pid_runs_equal_sim_run():
    mc = studies.monte_carlo(PAPER, 3, controller="pid", rate=500.0, seed=4)
    cfg = at_controller_period(PAPER, 1 / 500)
    reference = trajectory.levelling(PAPER, dt=1 / 500)
    runs = sim.run(cfg, reference, sim.pid(period=1 / 500), seeds=list(mc.table["seed"]))
    for (_, row), run in zip(mc.table.iterrows(), runs, strict=True):
        e = run.tip - run.tip_desired
        assert row["z_max_abs"] == np.max(np.abs(e[:, 1]))
        assert row["x_rmse"] == np.sqrt(np.mean(e[:, 0] ** 2))


def test_tables_are_identical_whatever_the_executor(cluster_client):
    local = studies.monte_carlo(REALISTIC, 10, seed=3, chunk_size=4)
    assert (local.table["status"] == "ok").all()
    assert local.table["soil.paper.k_c"].nunique() == 10  # the realistic spreads are drawn
    with ThreadPoolExecutor(2) as pool:
        threads = studies.monte_carlo(REALISTIC, 10, seed=3, executor=pool, chunk_size=3)
    dask = studies.monte_carlo(REALISTIC, 10, seed=3, executor=cluster_client, chunk_size=2)
    dask_futures = studies.monte_carlo(
        REALISTIC, 10, seed=3, executor=cluster_client.get_executor(), chunk_size=7
    )
    for other in (threads, dask, dask_futures):
        pd.testing.assert_frame_equal(
            _reproducible(local.table), _reproducible(other.table), check_exact=True
        )
        np.testing.assert_array_equal(local.envelope_e, other.envelope_e)


def test_sweep_on_the_cluster_equals_the_local_sweep(cluster_client):
    grid = {"soil.paper.k_c": [1.0e5, 3.0e5], "controller": ["lqg-discrete", "pid"]}
    local = studies.sweep(PAPER, grid, seeds=range(2))
    dask = studies.sweep(PAPER, grid, seeds=range(2), executor=cluster_client, chunk_size=1)
    pd.testing.assert_frame_equal(_reproducible(local), _reproducible(dask), check_exact=True)
    assert len(local) == 8
    assert list(local.columns[:1]) == ["soil.paper.k_c"]
    # Each point's rows are the Monte Carlo's of that point's configuration.
    for (k_c, ctl), rows in local.groupby(["soil.paper.k_c", "controller"]):
        mc = studies.monte_carlo(PAPER.set(f"soil.paper.k_c={k_c!r}"), 2, controller=ctl)
        assert list(rows["z_max_abs"]) == list(mc.table["z_max_abs"])
    # A harder soil pushes the tip off the grade more, for both controllers.
    for ctl in ("lqg-discrete", "pid"):
        z = local[local["controller"] == ctl].groupby("soil.paper.k_c")["z_max_abs"].mean()
        assert z[3.0e5] > z[1.0e5]


def test_failed_and_diverged_runs_are_rows():
    # A nominal k_c near the bound with a COV of 1: some drawn soils leave the allowed range
    # (a failed draw, named by its key), the others load the arm far beyond its cylinders.
    cfg = PAPER.set("soil.paper.k_c=8e7")
    mc = studies.monte_carlo(cfg, 12, uncertainty={"soil": {"k_c_cov": 1.0}})
    status = set(mc.table["status"])
    assert status <= {"ok", "failed", "diverged"} and status != {"ok"}
    failed = mc.table[mc.table["status"] != "ok"]
    assert failed["error"].map(lambda e: isinstance(e, str) and len(e) > 0).all()
    assert failed["z_max_abs"].isna().all()
    bad_draw = failed[failed["error"].str.contains("soil.paper.k_c")]
    assert (bad_draw["error"].str.startswith("ConfigError")).all()
    assert mc.summary()["failures"] == len(failed)


def test_a_machine_held_by_the_soil_is_a_stalled_row():
    # A soil five times as resistant as the nominal holds the bucket: its cylinders reach the
    # relief pressure and the tip stops.
    hard = REALISTIC.set("soil.paper.k_c=9e5")
    mc = studies.monte_carlo(hard, 3, uncertainty=False, keep_series=True)
    assert list(mc.table["status"]) == ["stalled"] * 3
    relief = REALISTIC["hydraulics"]["relief_pressure"]
    for _, row in mc.table.iterrows():
        match = re.match(
            r"stalled at t = ([0-9.]+) s: the (.+?) cylinders? at the force limit", row["error"]
        )
        assert match, row["error"]
        t_stall, names = float(match[1]), match[2].split(" and ")
        # The documented definition, checked on the run's own series: over the 0.5 s from t_stall
        # each named cylinder has a chamber at >= 98 % of the relief pressure at every sample, and
        # the tip advances along the path (-x) less than a quarter of the reference's advance.
        run = mc.series[int(row["index"])]
        window = (run.t >= t_stall - 1e-9) & (run.t <= t_stall + 0.5 + 1e-9)
        p = run.pressures[window].reshape(-1, 3, 2).max(axis=2)
        for name in names:
            assert (p[:, ["boom", "stick", "bucket"].index(name)] >= 0.98 * relief).all()
        tip, ref = run.tip[window, 0], run.tip_desired[window, 0]
        assert tip[0] - tip[-1] < 0.25 * (ref[0] - ref[-1])
        assert np.isfinite(row["x_max_abs"])  # a stalled run finished: its metrics are kept
    s = mc.summary()
    assert s["stalled"] == 3 and s["failures"] == 0
    assert np.isnan(s["levelling_error_m"]["x_max_abs"]["p50"])  # the percentiles leave it out
    # The nominal machine in the nominal soil does the pass.
    nominal = studies.monte_carlo(REALISTIC, 3, uncertainty=False)
    assert (nominal.table["status"] == "ok").all() and nominal.table["error"].isna().all()


def test_summary_and_files(tmp_path):
    mc = studies.monte_carlo(PAPER, 6, uncertainty={"soil": {"psi": [0.05, 0.3]}})
    s = mc.summary()
    z = mc.table["z_max_abs"].to_numpy()
    assert s["levelling_error_m"]["z_max_abs"]["p95"] == np.percentile(z, 95)
    assert s["levelling_error_m"]["z_max_abs"]["max"] == z.max()
    assert s["runs"] == 6 and s["failures"] == 0 and s["stalled"] == 0 and s["preset"] is None
    assert mc.envelope_e.shape[0] == 6 and mc.envelope_e.shape[2] == 2
    assert not mc.series
    written = mc.write(tmp_path)
    names = {p.name for p in written}
    assert {"summary.json", "fig_mc_errors.png", "fig_mc_envelope.png"} <= names
    table = next(p for p in written if p.stem == "runs")
    read = pd.read_parquet(table) if table.suffix == ".parquet" else pd.read_csv(table)
    assert len(read) == 6


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="controller must be one of"):
        studies.monte_carlo(PAPER, 2, controller="lqr")
    with pytest.raises(ValueError, match="runs must be a positive"):
        studies.monte_carlo(PAPER, 0)
    with pytest.raises(TypeError, match="executor must be"):
        studies.monte_carlo(PAPER, 1, executor=object())
    with pytest.raises(ConfigError, match="uncertainty.soil.k_c_cov"):
        studies.monte_carlo(PAPER, 1, uncertainty={"soil": {"k_c_cov": 5.0}})
    with pytest.raises(ValueError, match="no values"):
        studies.sweep(PAPER, {"soil.paper.k_c": []})
