"""The plant's sim-link partner: the first firmware binds, strangers are counted, and a move
needs the session token (or, without one, the same host and system id after a silence)."""
import pytest

from quadsitl_common import sim_codec as sc
from quadsitl_common import sim_token
from sitl_plant.sim_partner import VERIFY_PER_S, SimPartner

FW = ("127.0.0.1", 40001)
NEW_PORT = ("127.0.0.1", 40002)
STRANGER = ("127.0.0.1", 40999)
TOKEN = "00112233445566778899aabbccddeeff"
NOW_S = 1_800_000_000.25


class Clock:
    def __init__(self, t=100.0):
        self.t = t

    def __call__(self):
        return self.t


def heartbeat(sysid=1, custom_mode=0):
    data = sc.SimCodec(sysid, 1).pack(sc.HEARTBEAT, 2, 12, 0, custom_mode, 0, 3)
    return sc.SimCodec.parse(data)[0]


def controls(sysid=1):
    data = sc.SimCodec(sysid, 1).pack(sc.HIL_ACTUATOR_CONTROLS, 2500, [0.0] * 16, 128, 1)
    return sc.SimCodec.parse(data)[0]


def proof(addr, slot_s=int(NOW_S), sysid=1, token=TOKEN):
    return heartbeat(sysid, sim_token.tag(token, sysid, addr[1], slot_s))


def partner(token=None, silence_s=0.05):
    said, mono, wall = [], Clock(), Clock(NOW_S)
    p = SimPartner(token=token, silence_s=silence_s, say=said.append, monotonic=mono, wall_clock=wall)
    return p, said, mono, wall


def test_the_first_heartbeat_binds_and_a_strangers_traffic_is_counted_per_kind_and_said_once():
    p, said, mono, _ = partner()
    assert p.consider(heartbeat(), FW) and p.addr == FW and p.system_id == 1
    for _ in range(5):
        p.heard()
        assert not p.consider(heartbeat(sysid=7), STRANGER)
        assert not p.consider(controls(), STRANGER)
    assert not p.consider([], STRANGER)                 # a malformed datagram
    assert p.addr == FW
    assert p.stats.counts == {"heartbeat": 5, "actuator controls": 5, "other": 1}
    assert sum("ignored a stranger" in line for line in said) == 1
    assert "strangers ignored: actuator controls 5, heartbeat 5, other 1" in p.stats.line()


def test_no_token_a_move_needs_the_same_host_and_system_id_after_the_old_address_went_silent():
    p, said, mono, _ = partner(silence_s=0.05)
    p.consider(heartbeat(), FW)
    mono.t += 0.01
    assert not p.consider(heartbeat(), NEW_PORT)                       # the firmware still answers
    mono.t += 0.1
    assert not p.consider(heartbeat(sysid=2), NEW_PORT)               # another system id
    assert not p.consider(heartbeat(), ("10.0.0.5", FW[1]))           # another host
    assert p.addr == FW
    assert p.consider(heartbeat(), NEW_PORT) and p.addr == NEW_PORT   # a rebooted firmware
    assert p.stats.moves == 1
    assert p.stats.refused_claims == {"the firmware is still answering": 1, "another system id": 1,
                                      "another host": 1}
    assert any("reclaimed the link" in line for line in said)


def test_with_a_token_only_a_heartbeat_proving_it_binds():
    p, said, _, _ = partner(token=TOKEN)
    assert not p.consider(heartbeat(), FW)                              # custom_mode 0: no proof
    assert not p.consider(proof(FW, token="wrong"), FW)
    assert p.addr is None
    assert any("no proof of the session token" in line for line in said)
    assert p.consider(proof(FW), FW) and p.addr == FW


def test_with_a_token_a_relaunched_firmware_reclaims_at_once_and_a_replay_does_not():
    p, _, mono, wall = partner(token=TOKEN)
    p.consider(proof(FW), FW)
    sniffed = proof(FW)
    p.heard()
    assert not p.consider(sniffed, STRANGER)              # the tag names the sender's port
    wall.t += 1.0
    assert p.consider(proof(NEW_PORT, int(wall.t)), NEW_PORT)   # no silence needed: the token proves it
    assert p.addr == NEW_PORT
    # the old port freed and taken by a stranger replaying the old heartbeat: its second has passed
    assert not p.consider(sniffed, FW)
    assert p.stats.refused_claims["a replayed proof"] == 1
    wall.t += 10.0                                         # far outside the window
    assert not p.consider(proof(STRANGER, int(NOW_S) + 1), STRANGER)
    assert p.addr == NEW_PORT


def test_tag_guessing_is_limited_by_the_check_budget():
    p, _, mono, _ = partner(token=TOKEN)
    for guess in range(200):
        p.consider(heartbeat(custom_mode=guess), STRANGER)
    refused = p.stats.refused_claims
    assert refused["no proof of the session token"] == pytest.approx(VERIFY_PER_S, abs=1)
    assert refused["over the check budget"] == 200 - refused["no proof of the session token"]
    mono.t += 1.0                                          # the budget refills
    assert p.consider(proof(FW), FW)


def test_the_tag_depends_on_every_input_and_the_token_file_wins_over_the_environment(tmp_path):
    base = sim_token.tag(TOKEN, 1, 40001, 5)
    assert len({base, sim_token.tag(TOKEN, 2, 40001, 5), sim_token.tag(TOKEN, 1, 40002, 5),
                sim_token.tag(TOKEN, 1, 40001, 6), sim_token.tag("other", 1, 40001, 5)}) == 5
    assert sim_token.verified_slot(TOKEN, 1, 40001, base, 5.9) == 5
    assert sim_token.verified_slot(TOKEN, 1, 40001, base, 9.0) is None
    f = tmp_path / "token"
    f.write_text("from-file\n")
    assert sim_token.token_from(str(f), {sim_token.TOKEN_ENV: "from-env"}) == "from-file"
    assert sim_token.token_from(None, {sim_token.TOKEN_ENV: "from-env"}) == "from-env"
    assert sim_token.token_from(None, {}) is None
    with pytest.raises(sim_token.TokenError, match="empty"):
        (tmp_path / "empty").write_text("")
        sim_token.token_from(str(tmp_path / "empty"))
    assert sim_token.new_token() != sim_token.new_token()
