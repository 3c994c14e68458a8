"""Scenario files: the shipped ones, the command script and plant options built from them, and
the refusals (each names the file and the key)."""
import pytest

from gcs_tools.compare import scenario as scn

CIRCLE = """
[scenario]
name = "mine"
duration_s = 30
[start]
takeoff_alt_m = 2.5
settle_s = 3
[trajectory]
kind = "circle"
radius_m = 3
period_s = 18.85
rise_m = 1
[metrics]
steady_from_s = 20
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_shipped_scenario_loads_and_the_seeds_circle_is_r3_1m_up_at_1m_s():
    for name in scn.SHIPPED:
        assert scn.resolve(name).name == name
    c = scn.resolve("circle")
    assert (c.radius_m, c.rise_m) == (3.0, 1.0)
    assert 2 * 3.141592653589793 * c.radius_m / c.period_s == pytest.approx(1.0, abs=1e-3)
    assert c.duration_s >= c.period_s * 2                       # two periods: a steady window after the first
    step = scn.resolve("circle-step")
    assert (step.disturbance_at_s, step.disturbance_m_s2) == (1.0, (0.5, 0.0, 0.0))
    assert scn.resolve("wind").wind_ned_m_s == (3.0, 0.0, 0.0)
    bike = scn.resolve("bike-path")
    assert bike.kind == "mission" and len(bike.mission().items) >= 5


def test_the_command_script_starts_every_controller_at_the_same_t0():
    c = scn.resolve("circle-step")
    assert c.commands() == f"1:arm;1.5:takeoff 2.5;{c.t0_s:g}:circle 3 18.85 1"
    assert c.t0_s == 1.5 + 4 + 3               # take-off at 1.5 s, 2.5 m at 2 m/s + 2 s margin (whole s), settle 3 s
    assert c.plant_args() == [f"--disturbance={c.t0_s + 1.0!r}:0.5,0.0,0.0"]    # plant time = T0 + at_s
    assert c.steady_window_s == (c.t0_s + 20, c.t0_s + 40)
    assert scn.resolve("bike-path").commands().endswith(f";{c.t0_s:g}:mission")
    assert scn.resolve("wind").plant_args() == ["--wind=3.0,0.0,0.0"]


def test_a_file_scenario_is_read_and_a_mission_file_is_relative_to_it(tmp_path):
    sc = scn.resolve(str(write(tmp_path, CIRCLE)))
    assert (sc.name, sc.duration_s, sc.seed) == ("mine", 30.0, 1)
    (tmp_path / "m.csv").write_text("lat,lon\n-15.7938,-47.8827\n-15.7936,-47.8830\n")
    sc = scn.load(write(tmp_path, '[trajectory]\nkind = "mission"\nfile = "m.csv"\nalt_m = 5\n', "m.toml"))
    assert sc.mission_file == str((tmp_path / "m.csv").resolve())
    assert {it.z for it in sc.mission().items if it.command == 16} == {5.0}      # NAV_WAYPOINT at alt_m


@pytest.mark.parametrize("text, words", [
    ("[scenaro]\n", "unknown section(s) ['scenaro']"),
    ("[scenario]\nduraton_s = 3\n", "[scenario]: unknown key(s) ['duraton_s']"),
    ("[scenario]\nduration_s = -1\n", "[scenario] duration_s = -1"),
    ("[scenario]\nseed = 1.5\n", "[scenario] seed = 1.5"),
    ("[start]\ntakeoff_alt_m = \"high\"\n", "[start] takeoff_alt_m = 'high'"),
    ("[trajectory]\nkind = \"square\"\n", "[trajectory] kind = 'square'"),
    ("[trajectory]\nkind = \"circle\"\nfile = \"x.plan\"\n", "['file'] do not apply to kind = \"circle\""),
    ("[trajectory]\nradius_m = 0\n", "[trajectory] radius_m = 0"),
    ("[trajectory]\nperiod_s = 1\n", "[trajectory] period_s = 1"),
    ("[trajectory]\nkind = \"mission\"\n", "[trajectory] file must name the mission file"),
    ("[trajectory]\nkind = \"mission\"\nfile = \"nowhere.plan\"\n", "[trajectory] file:"),
    ("[disturbance]\nat_s = 1\n", "[disturbance] needs at_s and accel_ned_m_s2"),
    ("[disturbance]\nat_s = 1\naccel_ned_m_s2 = [0.5, 0]\n", "[disturbance] accel_ned_m_s2 = [0.5, 0]"),
    ("[wind]\nned_m_s = [1, 2, nan]\n", "[wind] ned_m_s[2] = nan"),
    ("[metrics]\nsteady_from_s = 50\n", "[metrics] steady_from_s = 50"),
    ("not toml [", "not valid TOML"),
])
def test_bad_keys_and_values_are_refused_naming_the_key(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(scn.ScenarioError) as exc:
        scn.load(p)
    assert str(exc.value).startswith(f"{p}: ")
    assert words in str(exc.value)


def test_an_oversized_file_is_refused_before_it_is_read(tmp_path):
    p = tmp_path / "big.toml"
    with open(p, "wb") as f:
        f.truncate(scn.SCENARIO_FILE_MAX_BYTES + 1)
    with pytest.raises(scn.ScenarioError, match="scenario file is 1048577 bytes"):
        scn.load(p)


def test_an_unknown_name_lists_the_shipped_scenarios():
    with pytest.raises(scn.ScenarioError, match="circle, circle-step, wind, bike-path"):
        scn.resolve("spiral")
