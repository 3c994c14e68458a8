# Minimal fake PX4 for observing client traffic. Logs every received message.
import os, socket, time, struct, sys
os.environ['MAVLINK20'] = '1'
from pymavlink.dialects.v20 import common as mav
GCS_PORT = int(sys.argv[1]) if len(sys.argv) > 1 else 14550
LOCAL = int(sys.argv[2]) if len(sys.argv) > 2 else 18570
DUR = float(sys.argv[3]) if len(sys.argv) > 3 else 30
FTP_MODE = os.environ.get('FTP', 'nak')   # nak | silent
sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
sock.bind(('127.0.0.1', LOCAL)); sock.setblocking(False)
class W:  # file-like
    def write(self, b): sock.sendto(b, ('127.0.0.1', GCS_PORT))
m = mav.MAVLink(W(), srcSystem=1, srcComponent=1); m.robust_parsing = True
params = {'MIS_TAKEOFF_ALT': (2.5, mav.MAV_PARAM_TYPE_REAL32), 'COM_RC_IN_MODE': (4, mav.MAV_PARAM_TYPE_INT32), 'MPC_XY_CRUISE': (5.0, mav.MAV_PARAM_TYPE_REAL32)}
def pv(name, idx):
    v, t = params[name]
    f = struct.unpack('<f', struct.pack('<i', int(v)))[0] if t == mav.MAV_PARAM_TYPE_INT32 else float(v)
    m.param_value_send(name.encode(), f, t, len(params), idx)
custom_mode = (4 << 16) | (3 << 24)  # AUTO.LOITER
base_mode = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
mission_n = 0; t_end = time.time() + DUR; last_hb = 0
while time.time() < t_end:
    if time.time() - last_hb > 1:
        m.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, base_mode, custom_mode, mav.MAV_STATE_STANDBY); last_hb = time.time()
    try: data, addr = sock.recvfrom(4096)
    except BlockingIOError: time.sleep(0.005); continue
    for msg in (m.parse_buffer(data) or []):
        t = msg.get_type()
        if t != 'HEARTBEAT': print('RX', msg.get_srcSystem(), msg.get_srcComponent(), msg, flush=True)
        if t == 'FILE_TRANSFER_PROTOCOL':
            if FTP_MODE == 'silent': continue
            p = bytes(msg.payload); seq, sess, op, size, req, bc, pad, ofs = struct.unpack('<HBBBBBBI', p[:12])
            hdr = struct.pack('<HBBBBBBI', (seq + 1) % 65536, sess, 129, 1, op, 0, 0, 0) + bytes([10])  # NAK ERR_FileNotFound
            m.file_transfer_protocol_send(0, msg.get_srcSystem(), msg.get_srcComponent(), list(hdr.ljust(251, b'\0')))
        elif t == 'PARAM_REQUEST_LIST':
            for i, n in enumerate(params): pv(n, i)
        elif t == 'PARAM_REQUEST_READ':
            n = msg.param_id if msg.param_index < 0 else list(params)[msg.param_index]
            if n in params: pv(n, list(params).index(n))
        elif t == 'PARAM_SET':
            if msg.param_id in params:
                v = msg.param_value
                if params[msg.param_id][1] == mav.MAV_PARAM_TYPE_INT32: v = struct.unpack('<i', struct.pack('<f', v))[0]
                params[msg.param_id] = (v, params[msg.param_id][1]); pv(msg.param_id, list(params).index(msg.param_id))
        elif t == 'MISSION_COUNT':
            mission_n = msg.count
            if mission_n: m.mission_request_int_send(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type)
        elif t in ('MISSION_ITEM_INT', 'MISSION_ITEM'):
            if msg.seq + 1 < mission_n: m.mission_request_int_send(msg.get_srcSystem(), msg.get_srcComponent(), msg.seq + 1, msg.mission_type)
            else: m.mission_ack_send(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type)
        elif t == 'MISSION_REQUEST_LIST':
            m.mission_count_send(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type)
        elif t in ('COMMAND_LONG', 'COMMAND_INT'):
            if msg.command == mav.MAV_CMD_DO_SET_MODE:
                base_mode = int(msg.param1) | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED; custom_mode = (int(msg.param2) << 16) | (int(msg.param3) << 24)
            m.command_ack_send(msg.command, 0, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        elif t == 'SET_MODE':
            custom_mode = msg.custom_mode
