"""Long runs streamed to disk (simulate(stream=...), study/runstore.py): the same numbers as the
run kept in memory, read back by column or a piece at a time; the temporary file goes with the
run; the memory refusal counts what a streamed run keeps.  (Peak memory itself is measured by
benchmarks/bench_memory.py, not here.)"""
import gc
import pickle

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.distance import pdist

from workbench import cli, preset, simulate
from workbench.study import analysis, runstore
from workbench.study import simulate as sim

ARRAYS = ("G", "b_drag", "dcm_GB", "dcm_OB", "s_B")


@pytest.fixture(scope="module")
def pair():
    """A run over a revolution and a bit, in memory and streamed in row groups of 700 rows."""
    p = preset("I", "solar", duration_s=7000.0, step_first_rev_s=1.0)
    old = runstore.ROW_GROUP_ROWS
    runstore.ROW_GROUP_ROWS = 700
    try:
        return simulate(p, stream=False), simulate(p, stream=True)
    finally:
        runstore.ROW_GROUP_ROWS = old


def test_streamed_run_has_the_same_numbers_as_in_memory(pair):
    mem, st = pair
    assert st.streamed and not mem.streamed and len(st.store.row_groups()) > 5
    pd.testing.assert_frame_equal(st.df, mem.df, check_exact=True)
    for name in ARRAYS:
        assert np.array_equal(getattr(st, name), getattr(mem, name)), name
    pts = [[-2.5, 0.7, 0.7], [1.0, -0.3, 0.2]]
    assert np.array_equal(st.b_at(pts), mem.b_at(pts))
    for a, b in zip(st.field_stats(pts), mem.field_stats(pts)):
        assert np.array_equal(a, b)
    pd.testing.assert_frame_equal(st.steady(), mem.steady(), check_exact=True)
    assert np.array_equal(st.utc, mem.df["utc"].to_numpy())


def test_columns_and_pieces_cover_the_table_exactly(pair):
    mem, st = pair
    for a, b in ((0, 10), (650, 1500), (6000, None)):   # inside one row group and across them
        pd.testing.assert_frame_equal(st.columns(["b1_m_s2", "H_norm_Nms"], a, b),
                                      mem.df[["b1_m_s2", "H_norm_Nms"]].iloc[a:b], check_exact=True)
    for run in pair:
        pieces = list(run.iter_rows(rows=1000))
        assert len(pieces) > 1
        pd.testing.assert_frame_equal(pd.concat(pieces), mem.df, check_exact=True)


def test_a_streamed_df_is_read_once_while_held(pair):
    st = pair[1]
    df = st.df
    assert st.df is df          # shared while held ...
    ident = id(df)
    del df
    gc.collect()
    assert st._shared["df"]() is None   # ... and not kept by the run itself
    assert len(st.df) == len(st.t_s) and ident is not None


def test_the_temporary_store_goes_with_the_run():
    run = simulate(preset("II", "orbital", duration_s=600.0, step_first_rev_s=10.0), stream=True)
    folder = run.store.path.parent
    assert folder.exists()
    with pytest.raises(TypeError, match="local file"):
        pickle.dumps(run)
    del run
    gc.collect()
    assert not folder.exists()


def test_a_store_at_a_path_stays_and_is_plain_parquet(tmp_path):
    path = tmp_path / "run.parquet"
    run = simulate(preset("II", "orbital", duration_s=600.0, step_first_rev_s=10.0), stream=path)
    mem = simulate(preset("II", "orbital", duration_s=600.0, step_first_rev_s=10.0), stream=False)
    del run
    gc.collect()
    back = pd.read_parquet(path)          # another reader than ours
    assert np.array_equal(back["t_s"].to_numpy(), mem.t_s)
    assert np.array_equal(back["b_norm_m_s2"].to_numpy(), mem.df["b_norm_m_s2"].to_numpy())
    assert np.array_equal(back[runstore.array_columns("G")].to_numpy().reshape(-1, 3, 3), mem.G)


def test_long_runs_stream_by_default_and_the_refusal_counts_the_streamed_rows():
    year = preset("II", "orbital", duration_s=365 * 86400.0, step_after_s=1.0)
    assert sim.streams(year) and not sim.streams(preset("I", "solar"))
    streamed, kept = sim.estimate(year, streamed=True), sim.estimate(year, streamed=False)
    assert streamed.rows == kept.rows and streamed.bytes < 0.25 * kept.bytes
    budget = 0.5 * (streamed.bytes + kept.bytes) / sim.MEMORY_FRACTION
    assert sim.check_fits(year, available_bytes=budget, streamed=True).bytes <= streamed.bytes
    with pytest.raises(sim.DoesNotFitError, match="step_after_s"):
        sim.check_fits(year, available_bytes=budget, streamed=False)


def test_a_streamed_run_that_would_not_fit_on_disk_is_refused_with_a_step_that_fits(monkeypatch):
    import shutil
    from collections import namedtuple
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda folder: usage(1e9, 0.0, 1e9))
    p = preset("II", "orbital", duration_s=365 * 86400.0, step_after_s=1.0)
    with pytest.raises(sim.DoesNotFitError, match="on disk") as info:
        sim.check_fits(p, available_bytes=1e12, streamed=True)
    msg = str(info.value)
    assert msg.startswith("step_after_s=1 s")
    step = float(msg.rsplit(">=", 1)[1].split()[0])
    assert sim.estimate(p.replace(step_after_s=step)).rows * sim.DISK_BYTES_PER_ROW <= 0.9e9


@pytest.mark.parametrize("stream", [False, True])
def test_the_csv_written_a_piece_at_a_time_is_pandas_own(tmp_path, stream):
    # a fractional end time: pandas prints sub-second datetimes only in the chunks that have them
    run = simulate(preset("I", "solar", duration_s=40000.5), stream=stream)
    path = tmp_path / "run.csv"
    cli.write_csv(path, run, "run.csv")
    assert path.read_text() == run.df.to_csv()


def test_swept_region_by_blocks_is_the_diameter_of_the_whole_set(monkeypatch):
    rng = np.random.default_rng(7)
    b = rng.normal(size=(5000, 3)) * [3.0, 1.0, 0.2]
    whole = float(pdist(b[ConvexHull(b).vertices]).max())   # scipy's, in one piece
    assert analysis.swept_region_size(b) == whole
    monkeypatch.setattr(analysis, "HULL_BLOCK", 512)
    monkeypatch.setattr(analysis, "DISTANCE_BLOCK", 1000)
    assert analysis.swept_region_size(b) == whole


def test_blocks_and_array_rows_are_the_tables_and_arrays_rows(pair):
    """Run.block and Run.array_rows (what a recording of a long run reads) against the whole
    table and arrays, inside one row group and across them."""
    mem, st = pair
    names = ["b1_m_s2", "gamma_deg", "H_norm_Nms"]
    for a, b in ((0, 10), (650, 1500), (6000, None)):
        want = mem.df[names].iloc[a:b].to_numpy()
        for run in pair:
            got = run.block(names, a, b)
            assert got.flags.writeable and np.array_equal(got, want)
    n = len(mem.t_s)
    rows = np.r_[0, 3, 699, 700, 701, 2500, np.arange(4000, n, 97), n - 1]
    for name in ARRAYS:
        for run in pair:
            assert np.array_equal(run.array_rows(name, rows), getattr(mem, name)[rows]), name


def test_a_recording_read_in_pieces_is_the_recording_of_the_whole_arrays(pair, tmp_path, monkeypatch):
    """The recording reads a run a piece at a time (issue 22.2): with pieces of 500 rows (the
    transient, the windows and the row groups of 700 all cut across) the streamed run's
    recording has the series of the whole table (unwrapped, b in µm/s²) and the blueprint of
    one piece holding every row (the layout of the whole arrays)."""
    from workbench.output import recording
    from workbench.output.figures import unwrap_deg
    mem, st = pair
    cols = recording._series_columns(mem)
    want = mem.df[cols].to_numpy(dtype=np.float64, copy=True)
    for k in range(4):
        want[:, k] = unwrap_deg(want[:, k])
    want[:, 7:11] *= recording.UM_S2_PER_M_S2
    views = {}
    for rows, run in ((10**9, mem), (500, st)):
        monkeypatch.setattr(recording, "SERIES_READ_ROWS", rows)
        monkeypatch.setattr(recording, "SERIES_CHUNK_ROWS", 300)
        path = tmp_path / f"{rows}.rrd"
        recording.write_recording(path, [run], recording_id="pieces")
        t, v = recording.read_scalars(path, f"{recording.run_prefix(run)}/series")
        assert np.array_equal(t, np.round(mem.t_s * 1e9).astype(np.int64)) and np.array_equal(v, want)
        views[rows] = (recording.blueprint_views(path), _contents(path))
    assert views[500][0] == views[10**9][0]
    assert views[500][1] == views[10**9][1]      # the scene, hodograph, φ, drag: every row the same


def _contents(path):
    """Every logged row of a recording: (entity, component, static) -> sorted (times, value)."""
    import pyarrow as pa
    import rerun as rr
    out = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        rb = chunk.to_record_batch()
        times = [n for n in ("t", "utc") if n in rb.schema.names]
        when = list(zip(*[rb.column(n).cast(pa.int64()).to_pylist() for n in times])) or [()] * rb.num_rows
        for name in rb.schema.names:
            if ":" in name and not name.startswith("RecordingInfo:start_time"):
                out.setdefault((str(chunk.entity_path), name, chunk.is_static), []).extend(
                    zip(when, map(repr, rb.column(name).to_pylist())))
    return {k: sorted(v) for k, v in out.items()}
