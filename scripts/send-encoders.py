#!/usr/bin/env python3
"""Reference sender of the omniloc live encoder protocol (docs/live.md).

Streams the rows of an encoders.csv (`t,enc1,...,encN`) one line per sample, paced by its t
column, over UDP or a serial port. Standard library only (serial: termios on POSIX).

  scripts/send-encoders.py run/encoders.csv --udp 127.0.0.1:5005
  scripts/send-encoders.py run/encoders.csv --serial /dev/ttyUSB0 --baud 115200
  scripts/send-encoders.py run/encoders.csv --udp 127.0.0.1:5005 --speed 0   # as fast as possible
"""
import argparse
import os
import socket
import sys
import termios
import time

BAUDS = {9600: termios.B9600, 19200: termios.B19200, 38400: termios.B38400, 57600: termios.B57600,
         115200: termios.B115200, 230400: termios.B230400}


def open_serial(path, baud):
    fd = os.open(path, os.O_WRONLY | os.O_NOCTTY)
    attrs = termios.tcgetattr(fd)
    attrs[0] = 0                     # iflag: raw
    attrs[1] = 0                     # oflag: raw
    attrs[2] = termios.CS8 | termios.CREAD | termios.CLOCAL
    attrs[3] = 0                     # lflag: raw
    attrs[4] = attrs[5] = BAUDS[baud]
    termios.tcsetattr(fd, termios.TCSANOW, attrs)
    return lambda line: os.write(fd, line)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", help="encoders.csv to stream")
    ap.add_argument("--udp", help="HOST:PORT, one datagram per line")
    ap.add_argument("--serial", help="serial device, e.g. /dev/ttyUSB0")
    ap.add_argument("--baud", type=int, default=115200, choices=sorted(BAUDS))
    ap.add_argument("--speed", type=float, default=1.0, help="playback speed (0 = no pacing)")
    ap.add_argument("--restamp", action="store_true", help="replace t by the sender's clock (time.monotonic)")
    args = ap.parse_args()
    if bool(args.udp) == bool(args.serial):
        ap.error("give exactly one of --udp and --serial")
    if args.udp:
        host, port = args.udp.rsplit(":", 1)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        send = lambda line: sock.sendto(line, (host, int(port)))
    else:
        send = open_serial(args.serial, args.baud)
    start = time.monotonic()
    t0 = None
    sent = 0
    with open(args.csv) as f:
        for number, row in enumerate(f, 1):
            row = row.strip()
            if not row or row.startswith("#") or row.startswith("t,"):
                continue
            t = float(row.split(",", 1)[0])
            if t0 is None:
                t0 = t
            if args.speed > 0:
                delay = start + (t - t0) / args.speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if args.restamp:
                row = "%.6f,%s" % (time.monotonic() - start, row.split(",", 1)[1])
            send((row + "\n").encode("ascii"))
            sent += 1
    print("send-encoders: sent %d samples" % sent, file=sys.stderr)


if __name__ == "__main__":
    main()
