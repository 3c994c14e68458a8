"""A campaign file becomes the same matrix of rows every time, and a wrong key is named."""
import textwrap

import pytest

from gcs_tools.campaign import spec

ROOT = __import__("pathlib").Path(__file__).resolve().parents[3]


def write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_the_matrix_is_the_product_of_the_axes_in_file_order(tmp_path):
    c = spec.load(write(tmp_path, """
        [campaign]
        duration_s = 5
        [axes]
        seed = { from = 3, count = 4 }
        wind_ned_m_s = [[0, 0, 0], [2, -1, 0]]
        board = ["pixhawk", "mega2560"]
        [axes.param]
        MPC_XY_VEL_MAX = [3.0, 4.0]
    """))
    rows = c.rows()
    assert c.size == len(rows) == 32
    assert rows[0] == {"run_id": "r0000", "seed": 3, "wind_ned_m_s": [0, 0, 0], "board": "pixhawk",
                       "param.MPC_XY_VEL_MAX": 3.0}
    assert rows[1]["param.MPC_XY_VEL_MAX"] == 4.0 and rows[-1]["seed"] == 6
    assert len({r["run_id"] for r in rows}) == 32
    assert c.row("r0005") == rows[5]
    with pytest.raises(spec.CampaignError, match="no run 'r9999'"):
        c.row("r9999")


def test_random_axes_are_drawn_from_the_campaign_seed_and_stay_put(tmp_path):
    text = """
        [campaign]
        name = "same"
        seed = {seed}
        [axes]
        turbulence_m_s = {{ uniform = [0.0, 1.0], samples = 3 }}
        [axes.airframe]
        "body.mass_kg" = {{ tolerance = 0.1, samples = 4 }}
        "motors.c_kgf_per_v" = {{ tolerance = 0.05, samples = 2 }}
    """
    a = spec.load(write(tmp_path, text.format(seed=7), "a.toml"))
    b = spec.load(write(tmp_path, text.format(seed=7), "b.toml"))
    other = spec.load(write(tmp_path, text.format(seed=8), "o.toml"))
    assert a.rows() == b.rows() and a.digest == b.digest
    assert a.rows() != other.rows() and a.digest != other.digest
    masses = dict((ax.name, ax.values) for ax in a.axes)["airframe.body.mass_kg"]
    assert len(set(masses)) == 4 and all(0.486 <= m <= 0.594 for m in masses)       # 0.540 kg +-10 %
    motors = dict((ax.name, ax.values) for ax in a.axes)["airframe.motors.c_kgf_per_v"]
    assert all(len(m) == 4 and len(set(m)) == 4 for m in motors)                     # each motor its own draw
    assert all(0.398 * 0.95 <= c <= 0.398 * 1.05 for m in motors for c in m)


@pytest.mark.parametrize("text,message", [
    ("[campaign]\nduraton_s = 5\n", r"\[campaign\]: unknown key\(s\) \['duraton_s'\]"),
    ("[axes]\nwindd = [1]\n", "unknown axis 'windd'"),
    ("[axes]\nwind_ned_m_s = [[1, 2]]\n", "wind_ned_m_s: value \\[1, 2\\] is not valid"),
    ("[axes]\nbattery_soc = [1.5]\n", "battery_soc: value 1.5"),
    ("[axes]\nboard = ['stm32']\n", "board: value 'stm32'"),
    ("[axes]\ncontroller = ['pid9']\n", "controller: value 'pid9'"),
    ("[axes.param]\nNOPE = [1]\n", "no parameter 'NOPE'"),
    ("[axes.param]\nMPC_XY_VEL_MAX = [500.0]\n", "outside MPC_XY_VEL_MAX's range"),
    ("[axes.airframe]\n'body.mass' = [1.0]\n", "the airframe has no 'body.mass'"),
    ("[axes]\nturbulence_m_s = { tolerance = 0.1, samples = 2 }\n", "tolerance needs a nominal"),
    ("[axes]\nturbulence_m_s = { uniform = [1, 0], samples = 2 }\n", "low <= high"),
    ("[axes]\nseed = []\n", "non-empty list"),
    ("[pass]\nmax_sped_m_s = 4\n", "unknown criteria \\['max_sped_m_s'\\]"),
    ("[pass]\nmax_speed_m_s = -4\n", "max_speed_m_s = -4"),
    ("[metrics]\nkeep = ['iadu', 'joules']\n", "\\['joules'\\]"),
    ("[campaign]\nmission = 'missing.plan'\n", "mission 'missing.plan'"),
    ("[campaign\n", "not valid TOML"),
    ("[extra]\n", "unknown section"),
])
def test_a_wrong_file_is_refused_naming_the_key(tmp_path, text, message):
    with pytest.raises(spec.CampaignError, match=message):
        spec.load(write(tmp_path, text))


def test_the_shipped_examples_load():
    smoke = spec.load(ROOT / "examples" / "campaigns" / "smoke.toml")
    assert 15 <= smoke.size <= 30 and smoke.mission_items
    sweep = spec.load(ROOT / "examples" / "campaigns" / "wind_sweep.toml")
    assert 100 <= sweep.size <= 1000 and sweep.mission_items
    assert {a.name for a in sweep.axes} >= {"wind_ned_m_s", "airframe.body.mass_kg"}


def test_the_controller_axis_takes_every_registry_name(tmp_path):
    c = spec.load(write(tmp_path, """
        [axes]
        controller = ["lqr", "pd-track-dob", "smc-sat", "pid-opt"]
    """))
    assert [r["controller"] for r in c.rows()] == ["lqr", "pd-track-dob", "smc-sat", "pid-opt"]
    with pytest.raises(spec.CampaignError, match="controller: value 3 .*pd-track-dob"):
        spec.load(write(tmp_path, "[axes]\ncontroller = [3]\n"))     # a name, not the number


def test_a_missing_file_says_so(tmp_path):
    with pytest.raises(spec.CampaignError, match="No such file"):
        spec.load(tmp_path / "none.toml")
