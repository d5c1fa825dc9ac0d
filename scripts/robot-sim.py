#!/usr/bin/env python3
"""Reference robot-side program of omniloc live's command protocol (docs/live.md).

Plays a simulated four-wheel omni platform (the paper's layout, Nakazato et al. Eq. (1)) over
UDP, as a robot's firmware would: it receives wheel-rate command lines `seq,t,w1,...,w4`
[rad/s], lets each wheel servo follow its set-point (first-order lag, --servo-tau), moves the
platform without slip, and sends its encoder counters `t,enc1,...,enc4` at --rate Hz
(t on the robot's clock since start, counters as the platform.yaml describes them).
It stops the wheels by itself when no command line has come for --command-timeout s.
Standard library only.

  scripts/robot-sim.py --platform platform.yaml --commands-port 5006 --encoders 127.0.0.1:5005
  omniloc live --camera none --encoders udp:5005 --commands udp:127.0.0.1:5006 \\
               --platform platform.yaml --control square:0.5 --headless

--drop P drops each encoder datagram with probability P, --reorder P sends a datagram after the
next one with probability P (the network's faults). On SIGINT / SIGTERM / --duration it writes
--truth FILE (JSON: final true pose, counts) and --trajectory FILE (t, x, y, phi at 100 Hz).
"""
import argparse
import json
import math
import random
import re
import signal
import socket
import sys
import time


def read_platform(path):
    """The scalar fields of an omniloc platform.yaml (OpenCV FileStorage YAML)."""
    values = {}
    with open(path) as f:
        for number, line in enumerate(f, 1):
            m = re.match(r"^(\w+):\s*(\S+)\s*$", line)
            if m:
                values[m.group(1)] = (m.group(2), number)
            elif re.match(r"^wheels:", line):
                sys.exit("%s:%d: wheels: explicit wheel layouts are not played by this program "
                         "(the paper's layout only)" % (path, number))

    def get(key, default=None):
        if key not in values:
            if default is None:
                sys.exit("%s: %s: missing" % (path, key))
            return default
        text, number = values[key]
        try:
            return float(text)
        except ValueError:
            sys.exit("%s:%d: %s: not a number: %r" % (path, number, key, text))

    return {"r": get("wheel_radius"), "L": get("half_base"), "gear": get("gear_ratio", 1.0),
            "cpr": get("encoder_counts_per_rev"), "bits": int(get("encoder_bits", 0.0))}


# Paper layout (platform.h): rows [0,1,L], [1,0,L], [0,-1,L], [-1,0,L] / r.
def body_twist(rates, r, L):
    """Least-squares body twist (vx, vy, omega) of four wheel rates (J^+ in closed form)."""
    w1, w2, w3, w4 = rates
    return r * (w2 - w4) / 2.0, r * (w1 - w3) / 2.0, r * (w1 + w2 + w3 + w4) / (4.0 * L)


def parse_command(line, wheels):
    fields = line.strip().split(",")
    if len(fields) != wheels + 2:
        raise ValueError("%d fields, expected %d" % (len(fields), wheels + 2))
    seq = int(fields[0])
    rates = [float(v) for v in fields[2:]]
    if not all(math.isfinite(v) for v in rates):
        raise ValueError("non-finite rate")
    return seq, float(fields[1]), rates


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--platform", required=True, help="platform.yaml (paper layout)")
    ap.add_argument("--commands-port", type=int, required=True, help="UDP port to receive command lines on")
    ap.add_argument("--encoders", required=True, help="HOST:PORT to send encoder lines to")
    ap.add_argument("--rate", type=float, default=1000.0, help="encoder sample rate [Hz]")
    ap.add_argument("--servo-tau", type=float, default=0.02, help="wheel servo time constant [s]")
    ap.add_argument("--command-timeout", type=float, default=0.3, help="stop the wheels after this long without a command [s]")
    ap.add_argument("--drop", type=float, default=0.0, help="probability of dropping an encoder datagram")
    ap.add_argument("--reorder", type=float, default=0.0, help="probability of sending a datagram after the next")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=0.0, help="exit after this many seconds (0 = until a signal)")
    ap.add_argument("--truth", help="write the final true pose and counts here (JSON)")
    ap.add_argument("--trajectory", help="write the true trajectory here (CSV t,x,y,phi at 100 Hz)")
    args = ap.parse_args()

    p = read_platform(args.platform)
    counts_per_rad = p["gear"] * p["cpr"] / (2 * math.pi)
    modulo = 1 << p["bits"] if p["bits"] > 0 else None
    rng = random.Random(args.seed)
    host, port = args.encoders.rsplit(":", 1)
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    target = (host, int(port))
    cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    cmd.bind(("0.0.0.0", args.commands_port))
    cmd.setblocking(False)

    running = [True]
    signal.signal(signal.SIGINT, lambda *_: running.__setitem__(0, False))
    signal.signal(signal.SIGTERM, lambda *_: running.__setitem__(0, False))

    dt = 1.0 / args.rate
    theta = [0.0] * 4          # wheel angles [rad]
    rate = [0.0] * 4           # wheel rates [rad/s]
    setpoint = [0.0] * 4
    x = y = phi = 0.0          # true pose, world frame
    t = 0.0                    # robot clock [s] of the last sample
    last_command_t = None      # robot clock at the last command line
    stats = {"samples": 0, "sent": 0, "dropped": 0, "reordered": 0, "commands": 0, "bad_commands": 0,
             "seq_gaps": 0, "stops": 0, "timeouts": 0, "command_age_ms": []}
    last_seq = None
    held = None                # a datagram held back to be sent after the next
    trajectory = []
    start = time.monotonic()

    def send(line):
        nonlocal held
        if rng.random() < args.drop:
            stats["dropped"] += 1
            return
        if held is None and rng.random() < args.reorder:
            held = line
            stats["reordered"] += 1
            return
        out.sendto(line, target)
        stats["sent"] += 1
        if held is not None:
            out.sendto(held, target)
            stats["sent"] += 1
            held = None

    while running[0]:
        now = time.monotonic() - start
        if args.duration > 0 and now > args.duration:
            break
        while True:  # every command line that has arrived
            try:
                data = cmd.recv(65536)
            except BlockingIOError:
                break
            for line in data.decode("ascii", "replace").splitlines():
                if not line.strip():
                    continue
                try:
                    seq, t_cmd, rates = parse_command(line, 4)
                except ValueError as e:
                    stats["bad_commands"] += 1
                    print("robot-sim: command %r: %s (ignored)" % (line, e), file=sys.stderr)
                    continue
                if last_seq is not None and seq <= last_seq:
                    continue  # an older line arriving late
                if last_seq is not None and seq > last_seq + 1:
                    stats["seq_gaps"] += 1
                last_seq = seq
                setpoint = rates
                stats["commands"] += 1
                stats["stops"] += all(v == 0 for v in rates)
                stats["command_age_ms"].append(1e3 * (now - t_cmd))
                last_command_t = now
        if last_command_t is not None and now - last_command_t > args.command_timeout and any(setpoint):
            setpoint = [0.0] * 4
            stats["timeouts"] += 1
            print("robot-sim: no command for %.2f s: wheels stopped" % args.command_timeout, file=sys.stderr)
        while t + dt <= now:  # plant steps due, one encoder sample each
            a = min(1.0, dt / args.servo_tau) if args.servo_tau > 0 else 1.0
            old = list(rate)
            for i in range(4):
                rate[i] += a * (setpoint[i] - rate[i])
                theta[i] += 0.5 * (old[i] + rate[i]) * dt
            vx, vy, w = body_twist([0.5 * (o + n) for o, n in zip(old, rate)], p["r"], p["L"])
            mid = phi + 0.5 * w * dt
            x += (math.cos(mid) * vx - math.sin(mid) * vy) * dt
            y += (math.sin(mid) * vx + math.cos(mid) * vy) * dt
            phi += w * dt
            t += dt
            stats["samples"] += 1
            if stats["samples"] % max(1, int(round(args.rate / 100))) == 0:
                trajectory.append((t, x, y, phi))
            counts = []
            for th in theta:
                c = math.floor(th * counts_per_rad)
                counts.append(c % modulo if modulo else c)
            send(("%.6f,%s\n" % (t, ",".join(str(c) for c in counts))).encode("ascii"))
        time.sleep(0.0003)

    ages = sorted(stats.pop("command_age_ms"))
    summary = dict(stats, x=x, y=y, phi=phi, t=t, last_setpoint=setpoint,
                   command_age_ms_median=ages[len(ages) // 2] if ages else None,
                   command_age_ms_p99=ages[min(len(ages) - 1, int(0.99 * len(ages)))] if ages else None)
    if args.truth:
        with open(args.truth, "w") as f:
            json.dump(summary, f, indent=1)
    if args.trajectory:
        with open(args.trajectory, "w") as f:
            f.write("t,x,y,phi\n")
            for row in trajectory:
                f.write("%.6f,%.9f,%.9f,%.9f\n" % row)
    print("robot-sim: %d samples, %d sent, %d dropped, %d reordered; %d commands (%d stop lines, %d sequence gaps), "
          "final pose (%.4f m, %.4f m, %.3f deg)" % (stats["samples"], stats["sent"], stats["dropped"],
                                                    stats["reordered"], stats["commands"], stats["stops"],
                                                    stats["seq_gaps"], x, y, math.degrees(phi)), file=sys.stderr)


if __name__ == "__main__":
    main()
