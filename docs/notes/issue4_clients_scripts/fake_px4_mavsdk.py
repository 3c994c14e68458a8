# Fake PX4 for observing MAVSDK traffic (sends to 14540 from 14580).
import os, socket, time, struct, sys, math
os.environ['MAVLINK20'] = '1'
from pymavlink.dialects.v20 import common as mav
GCS_PORT, LOCAL, DUR = 14540, 14580, float(sys.argv[1]) if len(sys.argv) > 1 else 40
HOME = os.environ.get('HOME_POS', '1') == '1'
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); sock.bind(('127.0.0.1', LOCAL)); sock.setblocking(False)
class W:
    def write(self, b): sock.sendto(b, ('127.0.0.1', GCS_PORT))
m = mav.MAVLink(W(), srcSystem=1, srcComponent=1); m.robust_parsing = True
T0 = time.time()
params = {'MIS_TAKEOFF_ALT': (2.5, 9), 'SYS_HITL': (0, 6), 'MPC_XY_CRUISE': (5.0, 9), 'RTL_RETURN_ALT': (30.0, 9)}
def pv(n):
    v, t = params[n]; f = struct.unpack('<f', struct.pack('<i', int(v)))[0] if t == 6 else float(v)
    m.param_value_send(n.encode(), f, t, len(params), list(params).index(n))
LAT, LON, ALT = 473977420, 85455940, 488000
main, sub, armed = 4, 3, False
mission = []; upload_n = 0; cur = 0; t_reach = None; last1 = last10 = 0
S = mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL | mav.MAV_SYS_STATUS_SENSOR_3D_MAG | mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_PREARM_CHECK
def log(*a): print('%6.2f' % (time.time() - T0), *a, flush=True)
def send_home(): m.home_position_send(LAT, LON, ALT, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, int((time.time()-T0)*1e6))
while time.time() < T0 + DUR:
    now = time.time()
    if now - last1 > 1:
        last1 = now
        bm = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mav.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
        m.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, bm, (main << 16) | (sub << 24), mav.MAV_STATE_ACTIVE if armed else mav.MAV_STATE_STANDBY)
        m.sys_status_send(S, S, S, 100, 12000, -1, 80, 0, 0, 0, 0, 0, 0)
        m.extended_sys_state_send(0, mav.MAV_LANDED_STATE_IN_AIR if armed else mav.MAV_LANDED_STATE_ON_GROUND)
        m.mission_current_send(cur)
    if now - last10 > 0.1:
        last10 = now; m.global_position_int_send(int((now-T0)*1000), LAT, LON, ALT, 0, 0, 0, 0, 0)
    if t_reach and now > t_reach and main == 4 and sub == 4 and armed:
        m.mission_item_reached_send(cur); log('TX reached', cur)
        if cur + 1 < len(mission): cur += 1; t_reach = now + 1
        else: t_reach = None; sub = 3   # PX4: mission end -> AUTO.LOITER
        m.mission_current_send(cur)
    try: data, addr = sock.recvfrom(4096)
    except BlockingIOError: time.sleep(0.005); continue
    for msg in (m.parse_buffer(data) or []):
        t = msg.get_type(); src = (msg.get_srcSystem(), msg.get_srcComponent())
        if t != 'HEARTBEAT': log('RX', src, msg)
        elif not hasattr(sys, '_hb'): sys._hb = 1; log('RX', src, msg)
        if t == 'PARAM_REQUEST_READ':
            if msg.param_id in params: pv(msg.param_id)
        elif t == 'PARAM_SET' and msg.param_id in params:
            v = msg.param_value
            if params[msg.param_id][1] == 6: v = struct.unpack('<i', struct.pack('<f', v))[0]
            params[msg.param_id] = (v, params[msg.param_id][1]); pv(msg.param_id)
        elif t == 'MISSION_COUNT':
            upload_n = msg.count; mission = []
            m.mission_request_int_send(*src, 0, msg.mission_type)
        elif t == 'MISSION_ITEM_INT':
            mission.append(msg)
            if msg.seq + 1 < upload_n: m.mission_request_int_send(*src, msg.seq + 1, msg.mission_type)
            else: m.mission_ack_send(*src, 0, msg.mission_type); cur = 0; m.mission_current_send(0)
        elif t == 'MISSION_REQUEST_LIST':
            m.mission_count_send(*src, len(mission), msg.mission_type)
        elif t == 'MISSION_REQUEST_INT':
            it = mission[msg.seq]; it.target_system, it.target_component = src; m.send(it)
        elif t == 'MISSION_SET_CURRENT':
            cur = msg.seq; m.mission_current_send(cur)
        elif t in ('COMMAND_LONG', 'COMMAND_INT'):
            res = 0; c = msg.command
            if c == 512:   # REQUEST_MESSAGE
                mid = int(msg.param1)
                if mid == 242 and HOME: send_home()
                elif mid == 148 and os.environ.get('NOVER') != '1':
                    m.autopilot_version_send(mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED, 0x010E0000, 0, 0, 0, [0]*8, [0]*8, [0]*8, 0, 0, 1, [0]*18)
                else: res = 0
            elif c == 176: main, sub = int(msg.param2), int(msg.param3)
            elif c == 400:
                armed = msg.param1 == 1
            elif c == 300: main, sub = 4, 4; t_reach = time.time() + 1   # MISSION_START
            if main == 4 and sub == 4 and mission and t_reach is None and armed: t_reach = time.time() + 1
            m.command_ack_send(c, res, 0, 0, *src); log('TX ack', c, res, 'mode', main, sub, 'armed', armed)
