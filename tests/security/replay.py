#!/usr/bin/env python3
"""Capture the RTPS datagrams other processes send to one process, then send
them again, unchanged (a replay) or with one bit flipped (tampered).

Used by tests/security.rs inside netns-run (a private network namespace, in
which this process may open a packet socket on the loopback).

  replay.py capture --pid PID --seconds S --out FILE
      Every UDP datagram that starts with "RTPS", sent during S seconds to a
      unicast port of process PID from a port that is not PID's. FILE: one
      JSON object per line, {"port": P, "hex": "..."}. Prints a JSON summary.
  replay.py send --file FILE [--tamper]
      Sends every captured datagram again to 127.0.0.1:port, as captured or
      with the last byte's lowest bit flipped (the MAC of a protected RTPS
      message, or of its last protected submessage, ends the datagram).
      Prints {"sent": N}.

Only the standard library; no DDS.
"""
import argparse
import json
import os
import re
import socket
import struct
import sys
import time

ETH_P_ALL = 0x0003
PACKET_HOST = 0
# Ports every participant of a domain shares (the multicast discovery and
# user ports of RTPS's default port mapping: 7400 + 250 d and 7401 + 250 d).
SHARED = lambda d: {7400 + 250 * d, 7401 + 250 * d}


def udp_ports(pid):
    """The local UDP ports of the sockets process `pid` holds."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            m = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    ports = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) > 9 and f[9] in inodes:
                ports.add(int(f[1].rsplit(":", 1)[1], 16))
    return ports


def capture(pid, seconds, out):
    ports = udp_ports(pid)
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    unicast = ports - SHARED(domain)
    if not unicast:
        sys.exit(f"replay.py: process {pid} holds no unicast UDP port (ports {sorted(ports)})")
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    s.bind(("lo", 0))
    s.settimeout(0.1)
    n, size = 0, 0
    until = time.monotonic() + seconds
    with open(out, "w") as f:
        while time.monotonic() < until:
            try:
                frame, addr = s.recvfrom(65600)
            except socket.timeout:
                continue
            if addr[2] != PACKET_HOST or len(frame) < 14 + 20 + 8:
                continue
            if struct.unpack("!H", frame[12:14])[0] != 0x0800:
                continue
            ip = frame[14:]
            ihl = (ip[0] & 0x0F) * 4
            if ip[9] != 17:
                continue
            sport, dport = struct.unpack("!HH", ip[ihl : ihl + 4])
            payload = ip[ihl + 8 :]
            if dport in unicast and sport not in ports and payload[:4] == b"RTPS":
                f.write(json.dumps({"port": dport, "hex": payload.hex()}) + "\n")
                n += 1
                size += len(payload)
    print(json.dumps({"captured": n, "bytes": size, "ports": sorted(unicast)}))


def send(path, tamper):
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    n = 0
    for line in open(path):
        p = json.loads(line)
        data = bytearray(bytes.fromhex(p["hex"]))
        if tamper:
            data[-1] ^= 0x01
        out.sendto(bytes(data), ("127.0.0.1", p["port"]))
        n += 1
        if n % 50 == 0:
            time.sleep(0.002)  # do not overrun the receiver's socket buffer
    print(json.dumps({"sent": n}))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture")
    c.add_argument("--pid", type=int, required=True)
    c.add_argument("--seconds", type=float, required=True)
    c.add_argument("--out", required=True)
    s = sub.add_parser("send")
    s.add_argument("--file", required=True)
    s.add_argument("--tamper", action="store_true")
    a = ap.parse_args()
    if a.cmd == "capture":
        capture(a.pid, a.seconds, a.out)
    else:
        send(a.file, a.tamper)


if __name__ == "__main__":
    main()
