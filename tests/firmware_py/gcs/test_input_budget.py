"""The GCS input budget: a flood is cut to a bounded amount of work a tick and counted; bursts
wait in the backlog; requests that are answered are limited per sender and per link; the
parameter list is not restarted by repeats; SYS_STATUS and the exit report say what was dropped."""
import math

from firmware_py.gcs import input_budget as ib
from firmware_py.gcs.input_budget import LinkInput, ReplyLimiter
from quadsitl_common.mavlink_udp import mavlink as M, new_codec
from tests.firmware_py.gcs.fakes import TICK_US, Bench, of_type


def flood(b, msgs, link=0):
    b.links[link].inbox.extend(m.pack(b.client) for m in msgs)


def test_a_flood_is_handled_within_the_budget_and_the_rest_counted():
    b = Bench()
    n = 500
    flood(b, [b.client.command_long_encode(1, 1, 31999, 0, *[math.nan] * 7) for _ in range(n)])
    out = b.tick()
    assert len(of_type(out, "COMMAND_ACK")) <= ib.MESSAGES_PER_TICK
    inp = b.gcs.links[0].input
    assert inp.received == min(n, ib.READ_PER_TICK)
    assert inp.dropped == inp.received - ib.SENDER_BACKLOG          # one sender: its places wait, the rest is cut
    assert "gcs link: input over budget, dropped" in [t.text for t in of_type(out, "STATUSTEXT")]
    report = b.gcs.bad
    assert report["gcs: datagrams dropped over the input budget"] == inp.dropped


def test_a_burst_within_the_backlog_is_all_answered_a_few_ticks_later():
    b = Bench()
    names = [row.name for row in (b.params.by_index(i)[0] for i in range(b.params.count))]   # a `param load`
    flood(b, [b.client.param_request_read_encode(1, 1, name.encode(), -1) for name in names])
    values = []
    for _ in range(len(names) // ib.MESSAGES_PER_TICK + 2):     # 8 a tick
        values += of_type(b.tick(), "PARAM_VALUE")
    assert sorted(v.param_id for v in values) == sorted(names)
    assert b.gcs.links[0].input.dropped == 0


def test_bytes_are_budgeted_too_and_a_huge_datagram_is_dropped_unparsed():
    b = Bench()
    b.links[0].inbox += [b"\xfd" + bytes(65_000), b"\x00" * 1500, b"\x00" * 1500]
    b.tick()
    inp = b.gcs.links[0].input
    assert (inp.oversized, inp.dropped) == (1, 1)
    assert len(inp.backlog) == 1                    # 2 x 1500 bytes do not fit one tick's 2 kB
    b.tick()
    assert not inp.backlog


def test_commands_from_one_sender_are_limited_and_another_sender_still_answered():
    b = Bench()
    flooder, other = new_codec(7, 1), new_codec(255, 190)
    acks = others = 0
    ticks = 400                                     # 1 s
    for k in range(ticks):
        b.links[0].inbox += [flooder.command_long_encode(1, 1, 31999, 0, *[math.nan] * 7).pack(flooder)
                             for _ in range(ib.MESSAGES_PER_TICK - 1)]
        if k % 10 == 0:                             # a ground station's 40 commands a second
            b.links[0].inbox.append(other.command_long_encode(1, 1, 31998, 0, *[math.nan] * 7).pack(other))
        out = b.tick()
        acks += sum(1 for m in of_type(out, "COMMAND_ACK") if m.command == 31999)
        others += sum(1 for m in of_type(out, "COMMAND_ACK") if m.command == 31998)
    assert acks <= ib.SENDER_BURST + ib.SENDER_REPLIES_PER_S * ticks * TICK_US / 1e6 + 1
    assert others == ticks // 10                    # every one of them answered
    assert b.gcs.links[0].input.limited > 2000


def test_many_made_up_senders_meet_the_links_bucket():
    lim = ReplyLimiter()
    allowed = sum(lim.allow(1, (sysid % 250 + 1, sysid // 250), 0) for sysid in range(5000))
    assert allowed == ib.LINK_BURST
    assert len(lim._senders) <= ib.MAX_SENDERS


def test_a_repeated_parameter_list_is_not_restarted_and_completes():
    b = Bench()
    b.send(b.client.param_request_list_encode(1, 1))
    values = of_type(b.tick(), "PARAM_VALUE")
    for _ in range(30):
        b.send(b.client.param_request_list_encode(1, 1))          # a GCS that keeps asking
        values += of_type(b.tick(), "PARAM_VALUE")
    indices = [v.param_index for v in values]
    assert indices[:b.params.count] == list(range(b.params.count))  # one list, in order, not restarted
    assert b.gcs.links[0].input.limited > 0


def test_lists_from_a_flooding_sender_stay_within_its_reply_share():
    b = Bench()
    sent = 0
    ticks = 400                                                     # 1 s
    for _ in range(ticks):
        b.send(b.client.param_request_list_encode(1, 1))
        sent += len(of_type(b.tick(), "PARAM_VALUE"))
    assert sent <= ib.SENDER_BURST + ib.SENDER_REPLIES_PER_S * ticks * TICK_US / 1e6 + b.params.count


def test_sys_status_reports_the_drop_rate_and_the_errors():
    b = Bench(streams=True)
    for _ in range(int(1.2e6 / TICK_US)):
        flood(b, [b.client.heartbeat_encode(M.MAV_TYPE_GCS, 8, 0, 0, 0) for _ in range(2 * ib.MESSAGES_PER_TICK)])
        out = b.tick()
    for _ in range(int(1e6 / TICK_US)):
        flood(b, [b.client.heartbeat_encode(M.MAV_TYPE_GCS, 8, 0, 0, 0) for _ in range(2 * ib.MESSAGES_PER_TICK)])
        out = b.tick()
        status = of_type(out, "SYS_STATUS")
        if status:
            break
    (s,) = status
    assert 4000 <= s.drop_rate_comm <= 6000             # twice the budget a tick: half dropped
    assert s.errors_comm == b.gcs.links[0].input.dropped % 65536


def test_link_input_drop_rate_is_over_the_last_window():
    inp = LinkInput("gcs")

    class Link:
        def __init__(self, n):
            self.n = n

        def receive(self, max_datagrams):
            return [b"x"] * min(self.n, max_datagrams)
    inp.fill(Link(0), 0)
    for t in range(1, 801):                         # 2 s: the backlog fills in the first
        inp.fill(Link(10), t * TICK_US)
        inp.begin_tick()
        for _ in range(5):                          # 5 of the 10 a tick handled
            if inp.next_datagram() is not None:
                inp.spent(1)
    assert 0.4 <= inp.drop_rate <= 0.6              # once the backlog is full, half is dropped


def test_a_flooding_sender_cannot_crowd_the_ground_station_out_of_the_backlog():
    b = Bench()
    flooder = new_codec(7, 1)
    for _ in range(50):
        b.links[0].inbox += [flooder.param_request_list_encode(1, 1).pack(flooder) for _ in range(50)]
        b.links[0].inbox.append(b.client.heartbeat_encode(M.MAV_TYPE_GCS, 8, 0, 0, 0).pack(b.client))
        b.tick()
    for _ in range(ib.BACKLOG_DATAGRAMS // ib.MESSAGES_PER_TICK):
        b.tick()                             # the last ones waited behind the flooder's places
    assert len(b.commander.heartbeats) == 50          # every GCS heartbeat got through
    assert b.gcs.links[0].input.dropped > 1000
