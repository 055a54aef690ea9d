"""Counts RTPS packets on loopback that carry each marker in plaintext.

Usage: sniff_rtps.py MARKER... ; prints `ready` once listening, then, when its standard input
closes, one JSON object: {"packets": N, "plaintext": {MARKER: packets containing it}}.
Needs a raw socket (root); run inside the test's network namespace, so it sees only the test's
traffic. Loopback shows each packet twice (sent and received); the counts include both.
"""
import json
import select
import socket
import sys

ETH_P_ALL = 0x0003
ETH_HEADER = 14
UDP_HEADER = 8


def rtps_payload(frame: bytes):
    if len(frame) < ETH_HEADER + 20 or frame[12:14] != b"\x08\x00" or frame[23] != 17:
        return None
    ip_header = (frame[ETH_HEADER] & 0x0F) * 4
    payload = frame[ETH_HEADER + ip_header + UDP_HEADER:]
    return payload if payload.startswith(b"RTPS") else None


def main():
    markers = [m.encode() for m in sys.argv[1:]]
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(ETH_P_ALL))
    sock.bind(("lo", 0))
    packets, plaintext = 0, {m.decode(): 0 for m in markers}
    print("ready", flush=True)
    while True:
        readable, _, _ = select.select([sock, sys.stdin], [], [])
        if sys.stdin in readable and not sys.stdin.buffer.read1(1):
            break
        if sock in readable:
            payload = rtps_payload(sock.recv(1 << 17))
            if payload is None:
                continue
            packets += 1
            for m in markers:
                if m in payload:
                    plaintext[m.decode()] += 1
    print(json.dumps({"packets": packets, "plaintext": plaintext}), flush=True)


if __name__ == "__main__":
    main()
