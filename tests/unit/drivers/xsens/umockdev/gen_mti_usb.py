#!/usr/bin/env python3
"""Writes mti.umockdev (a hand-described native-USB MTi: vendor 0x2639, an interrupt-only interface
0 and a vendor interface 1 with bulk IN 0x81 / bulk OUT 0x02) and mti.ioctl (the usbdevfs URB
script: the start-up commands the driver must send, the device's acks, an MTData2 stream, then an
URB completing with -ENODEV = the device was unplugged). Independent of the C++ code: frames are
built here from drivers/FORMATS.md §5.1/§5.4 with struct.pack (big-endian) and the checksum rule.

The stream (message i = 0 .. 99): PacketCounter i, SampleTimeFine 5000 + 25 i (400 Hz),
Acceleration (0.5, -0.25 + 0.001 i, 9.81) and RateOfTurn (0.01 i, 0.02, -0.03) in float32,
StatusWord 0. Message 37 is sent with a wrong checksum; message 60 is split over two URBs.
Run from this folder: python3 gen_mti_usb.py
"""
import struct

VENDOR, PRODUCT = 0x2639, 0x0017  # the product id is made up (native-USB PIDs: unverified)
READ_LEN = 512                    # bytes per IN transfer the driver submits (read_chunk_bytes)
IN_EP, OUT_EP = 0x81, 0x02
MESSAGES = 100


def frame(mid, payload=b""):
    body = bytes([0xFF, mid, len(payload)]) + payload
    return b"\xFA" + body + bytes([(-sum(body)) & 0xFF])


def mtdata2(i):
    items = struct.pack(">HBH", 0x1020, 2, i)
    items += struct.pack(">HBI", 0x1060, 4, 5000 + 25 * i)
    items += struct.pack(">HBfff", 0x4020, 12, 0.5, -0.25 + 0.001 * i, 9.81)
    items += struct.pack(">HBfff", 0x8020, 12, 0.01 * i, 0.02, -0.03)
    items += struct.pack(">HBI", 0xE020, 4, 0)
    return frame(0x36, items)


def urb(endpoint, data, status=0, buflen=None):
    if endpoint & 0x80:
        buflen = READ_LEN
    elif buflen is None:
        buflen = len(data)
    return "USBDEVFS_REAPURBNDELAY 0 3 %d %d 0 %d %d 0 %s" % (
        endpoint, status, buflen, len(data), data.hex().upper())


def descriptors():
    device = struct.pack("<BBHBBBBHHHBBBB", 18, 1, 0x0200, 0, 0, 0, 64, VENDOR, PRODUCT, 0x0100,
                         1, 2, 3, 1)
    itf0 = struct.pack("<BBBBBBBBB", 9, 4, 0, 0, 1, 0xFF, 0, 0, 0)
    ep_int = struct.pack("<BBBBHB", 7, 5, 0x83, 3, 64, 1)
    itf1 = struct.pack("<BBBBBBBBB", 9, 4, 1, 0, 2, 0xFF, 0, 0, 0)
    ep_in = struct.pack("<BBBBHB", 7, 5, IN_EP, 2, 512, 0)
    ep_out = struct.pack("<BBBBHB", 7, 5, OUT_EP, 2, 512, 0)
    rest = itf0 + ep_int + itf1 + ep_in + ep_out
    config = struct.pack("<BBHBBBBB", 9, 2, 9 + len(rest), 2, 1, 0, 0x80, 50) + rest
    return device + config


def main():
    d = descriptors().hex().upper()
    with open("mti.umockdev", "w") as f:
        f.write("\n".join([
            "P: /devices/pci0000:00/0000:00:14.0/usb1/1-1",
            "N: bus/usb/001/002=" + d,
            "E: DEVNAME=/dev/bus/usb/001/002",
            "E: DEVTYPE=usb_device",
            "E: DRIVER=usb",
            "E: PRODUCT=%x/%x/100" % (VENDOR, PRODUCT),
            "E: TYPE=0/0/0",
            "E: BUSNUM=001",
            "E: DEVNUM=002",
            "E: MAJOR=189",
            "E: MINOR=1",
            "E: SUBSYSTEM=usb",
            "A: bConfigurationValue=1",
            "A: bDeviceClass=00",
            "A: bNumConfigurations=1",
            "A: bNumInterfaces= 2",
            "A: busnum=1",
            "H: descriptors=" + d,
            "A: devnum=2",
            "A: idProduct=%04x" % PRODUCT,
            "A: idVendor=%04x" % VENDOR,
            "A: speed=480",
            "",
        ]))
    config = bytes.fromhex("10 20 FF FF 10 60 FF FF 40 20 01 90 80 20 01 90 E0 20 FF FF")
    lines = ["@DEV /dev/bus/usb/001/002 (usbdevfs)"]
    lines.append(urb(OUT_EP, frame(0x30)))                  # GoToConfig
    lines.append(urb(IN_EP, frame(0x31)))                   # GoToConfigAck
    lines.append(urb(OUT_EP, frame(0xC0, config)))          # SetOutputConfiguration
    lines.append(urb(IN_EP, frame(0xC1, config)))           # OutputConfiguration (echo)
    lines.append(urb(OUT_EP, frame(0x10)))                  # GoToMeasurement
    lines.append(urb(IN_EP, frame(0x11)))                   # GoToMeasurementAck
    stream = b""
    for i in range(MESSAGES):
        m = mtdata2(i)
        if i == 37:
            m = m[:-1] + bytes([m[-1] ^ 0x55])
        stream += m
    # 4 messages (4 x 54 bytes) per transfer, cut so that message 60 spans two transfers.
    size = len(mtdata2(0))
    cuts = list(range(0, 60 * size, 4 * size)) + [60 * size + 20] + list(
        range(60 * size + 20 + 4 * size, len(stream), 4 * size))
    cuts.append(len(stream))
    for a, b in zip(cuts, cuts[1:]):
        lines.append(urb(IN_EP, stream[a:b]))
    lines.append(urb(IN_EP, b"", status=-19))               # -ENODEV: unplugged
    with open("mti.ioctl", "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
