"""Results survive: rows appended as they come, a killed writer leaves nothing half-written,
--resume refuses another campaign's results, and no run is counted twice."""
import json
import math
import textwrap

import pytest

from gcs_tools.campaign import results, spec


@pytest.fixture
def campaign(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(textwrap.dedent("""
        [campaign]
        name = "store"
        [axes]
        seed = { from = 1, count = 6 }
        wind_ned_m_s = [[0, 0, 0], [1.5, 0, 0]]
        [metrics]
        keep = ["energy_wh", "max_tilt_deg"]
    """))
    return spec.load(p)


def fake_result(c, row, outcome="passed"):
    return {"run_id": row["run_id"], "inputs": json.dumps({k: v for k, v in row.items() if k != "run_id"}),
            "outcome": outcome, "failures": "" if outcome == "passed" else "max_tilt_deg 9 deg > 4",
            "error": "", "sim_s": 5.0, "m_energy_wh": 0.01 * len(row["run_id"]), "m_max_tilt_deg": math.nan,
            "tlog": "", "wall_s": 0.3}


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_rows_appended_in_batches_read_back_as_one_table(tmp_path, campaign, suffix):
    path = tmp_path / f"r{suffix}"
    store = results.ResultsStore(path, campaign, resume=False)
    rows = campaign.rows()
    store.append([results.flat(campaign, fake_result(campaign, r)) for r in rows[:5]])
    store.append([results.flat(campaign, fake_result(campaign, r, "failed")) for r in rows[5:]])
    store.append([results.flat(campaign, fake_result(campaign, rows[0], "failed"))])    # a duplicate: dropped
    store.close()
    back = results.read_rows(path)
    assert [r["run_id"] for r in back] == [r["run_id"] for r in rows]
    assert back[0]["outcome"] == "passed" and back[-1]["outcome"] == "failed"
    assert back[3]["a_wind_ned_m_s"] == "1.5,0,0" and back[3]["a_seed"] == "2"
    assert math.isnan(back[0]["m_max_tilt_deg"]) and back[0]["m_energy_wh"] == pytest.approx(0.05)
    assert results.read_meta(path)["digest"] == campaign.digest


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_resume_keeps_what_is_there_and_refuses_without_the_flag(tmp_path, campaign, suffix):
    path = tmp_path / f"r{suffix}"
    store = results.ResultsStore(path, campaign, resume=False)
    store.append([results.flat(campaign, fake_result(campaign, r)) for r in campaign.rows()[:4]])
    store.close()
    with pytest.raises(results.ResultsError, match="already holds results: pass --resume"):
        results.ResultsStore(path, campaign, resume=False)
    again = results.ResultsStore(path, campaign, resume=True)
    assert again.done == {"r0000", "r0001", "r0002", "r0003"}
    again.close()


def test_resume_refuses_results_of_another_matrix(tmp_path, campaign):
    path = tmp_path / "r.parquet"
    results.ResultsStore(path, campaign, resume=False).close()
    other = spec.load(_write(tmp_path, "[campaign]\nname = 'store'\n[axes]\nseed = [1, 2]\n"))
    with pytest.raises(results.ResultsError, match="another campaign matrix"):
        results.ResultsStore(path, other, resume=True)


def _write(tmp_path, text):
    p = tmp_path / "other.toml"
    p.write_text(text)
    return p


def test_a_part_being_written_when_the_client_died_is_ignored_and_cleared(tmp_path, campaign):
    path = tmp_path / "r.parquet"
    store = results.ResultsStore(path, campaign, resume=False)
    store.append([results.flat(campaign, fake_result(campaign, r)) for r in campaign.rows()[:2]])
    (path / ".tmp-part-00001-dead.parquet").write_bytes(b"PAR1 half a file")
    assert len(results.read_rows(path)) == 2
    results.ResultsStore(path, campaign, resume=True).close()
    assert not list(path.glob(".tmp-*"))


def test_a_torn_last_csv_line_is_dropped(tmp_path, campaign):
    path = tmp_path / "r.csv"
    store = results.ResultsStore(path, campaign, resume=False)
    store.append([results.flat(campaign, fake_result(campaign, r)) for r in campaign.rows()[:3]])
    store.close()
    with open(path, "a") as f:
        f.write("r0003,3,0,0,0,pass")              # the client killed mid-line
    assert [r["run_id"] for r in results.read_rows(path)] == ["r0000", "r0001", "r0002"]
    again = results.ResultsStore(path, campaign, resume=True)
    again.append([results.flat(campaign, fake_result(campaign, campaign.rows()[3]))])
    again.close()
    assert [r["run_id"] for r in results.read_rows(path)] == ["r0000", "r0001", "r0002", "r0003"]
