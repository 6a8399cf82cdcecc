#!/usr/bin/env python3
"""Writes the tiny pcap fixtures of tests/sensor_model/pcap_io_test.cpp (run from this folder).

Each file exercises one path of sensor_model/pcap_io.cpp; README.md lists what each one must do.
"""
import struct


def ip_checksum(header):
    s = sum(struct.unpack("!10H", header))
    while s >> 16:
        s = (s & 0xFFFF) + (s >> 16)
    return ~s & 0xFFFF


def ipv4(payload, proto=17, flags_fragment=0x4000, src=(192, 168, 1, 201), dst=(255, 255, 255, 255)):
    h = struct.pack("!BBHHHBBH4B4B", 0x45, 0, 20 + len(payload), 0, flags_fragment, 255, proto, 0, *src, *dst)
    h = h[:10] + struct.pack("!H", ip_checksum(h)) + h[12:]
    return h + payload


def udp(payload, sport, dport):
    return struct.pack("!HHHH", sport, dport, 8 + len(payload), 0) + payload


def ether(l3, ethertype=0x0800, vlan=None):
    head = b"\xff" * 6 + bytes([0x60, 0x76, 0x88, 0, 0, 0])
    if vlan is not None:
        head += struct.pack("!HH", 0x8100, vlan)
    return head + struct.pack("!H", ethertype) + l3


def data_payload(stamp_us):
    blocks = b"".join(struct.pack("<HH", 0xEEFF, (b * 17) % 36000) + bytes(96) for b in range(12))
    return blocks + struct.pack("<IBB", stamp_us, 0x37, 0x21)


def global_header(magic=0xA1B2C3D4, linktype=1):
    return struct.pack("<IHHiIII", magic, 2, 4, 0, 0, 65535, linktype)


def record(frame, ts=1325376000, us=0, caplen=None, length=None):
    caplen = len(frame) if caplen is None else caplen
    length = len(frame) if length is None else length
    return struct.pack("<IIII", ts, us, caplen, length) + frame[:caplen]


def data_frame(stamp_us=1000):
    return ether(ipv4(udp(data_payload(stamp_us), 2368, 2368)))


def write(name, content):
    with open(name, "wb") as f:
        f.write(content)


write("empty.pcap", b"")
write("truncated_header.pcap", global_header()[:10])
write("bad_magic.pcap", global_header(magic=0xDEADBEEF) + record(data_frame()))
write("truncated_record.pcap", global_header() + record(data_frame())[:16 + 100])
write("truncated_record_header.pcap", global_header() + record(data_frame()) + record(data_frame(2000))[:8])
write("bad_record_length.pcap", global_header() + struct.pack("<IIII", 1325376000, 0, 0x7FFFFFF0, 0x7FFFFFF0) + bytes(64))
write("unsupported_linktype.pcap", global_header(linktype=105) + record(data_frame()))

frames = [
    data_frame(1000),                                                      # data
    ether(ipv4(udp(bytes(512), 8308, 8308))),                              # position
    ether(ipv4(udp(data_payload(2000), 2368, 9999))),                      # foreign: other port
    ether(bytes(28), ethertype=0x0806),                                    # foreign: ARP
    ether(bytes(40) + udp(data_payload(3000), 2368, 2368), ethertype=0x86DD),  # foreign: IPv6
    ether(ipv4(bytes(20) + data_payload(4000), proto=6)),                  # foreign: TCP
    ether(ipv4(udp(data_payload(5000), 2368, 2368), flags_fragment=0x2000)),  # foreign: fragment
    ether(ipv4(udp(bytes(100), 2368, 2368))),                              # wrong payload size
    ether(ipv4(udp(data_payload(6000), 2368, 2368)), vlan=5),              # data (802.1Q tag)
]
body = b"".join(record(f, us=i) for i, f in enumerate(frames))
body += record(data_frame(7000), us=9, caplen=200)                         # truncated: caplen < len
body += record(ether(ipv4(b"")[:12]), us=10)                               # truncated: short IP header
write("foreign_packets.pcap", global_header() + body)
