#!/usr/bin/python3
"""Soak driver for `capwatch watchdog` (scripts/soak.sh runs it; standard library only).

Plays two robots (r1, r2) of the shipped two-robot cell at RATE Hz for DURATION seconds against a
server on 127.0.0.1:PORT and injects a fault every FAULT_EVERY seconds, in turn: a malformed line,
a NaN joint, a binary garbage line on a connection of its own, a stall of r1 longer than the stale
deadline, a flood of idle connections holding every slot, and a disconnect/reconnect of r1 (while
the idle connections still hold the slots, and with another flood while r1 is away). After each fault r2 sends RESET, so that the robots go
back to GO. It checks that every cycle both robots sent a valid state for is answered by exactly
one decision, samples the server's RSS and open file descriptors, and writes a JSON summary.

Loopback only; the loop is bounded by DURATION and stops by itself.
"""
import argparse
import json
import math
import os
import random
import selectors
import socket
import sys
import time

CYCLE_REASONS = {"no_history", "predicted_contact", "skipped_pair", "backend_failure",
                 "invalid_input", "latched"}


def proc_rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def proc_fds(pid):
    return len(os.listdir(f"/proc/{pid}/fd"))


def percentile(sorted_values, p):
    """Nearest rank, as the server's stats::describe."""
    if not sorted_values:
        return float("nan")
    k = max(1, math.ceil(p / 100.0 * len(sorted_values)))
    return sorted_values[k - 1]


class Conn:
    """A non-blocking line connection registered with the selector."""

    def __init__(self, sel, port, role):
        self.sock = socket.create_connection(("127.0.0.1", port))
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)
        self.role = role
        self.buf = b""
        self.closed = False
        self.sel = sel
        sel.register(self.sock, selectors.EVENT_READ, self)

    def send(self, data):
        if self.closed:
            return False
        try:
            self.sock.sendall(data)  # small lines; the kernel buffer takes them
            return True
        except (BlockingIOError, ConnectionError, OSError):
            return False

    def read_lines(self):
        """Lines received so far; sets closed on EOF or reset."""
        lines = []
        while True:
            try:
                chunk = self.sock.recv(65536)
            except BlockingIOError:
                break
            except (ConnectionError, OSError):
                chunk = b""
            if not chunk:
                self.close()
                break
            self.buf += chunk
        *done, self.buf = self.buf.split(b"\n")
        lines.extend(l.decode("ascii", "replace") for l in done)
        return lines

    def close(self):
        if self.closed:
            return
        self.closed = True
        try:
            self.sel.unregister(self.sock)
        except (KeyError, ValueError):
            pass
        self.sock.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--pid", type=int, required=True)
    ap.add_argument("--duration", type=float, required=True)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--stale-after", type=float, default=0.02)
    ap.add_argument("--fault-every", type=float, default=3.0)
    ap.add_argument("--idle-connections", type=int, default=20)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    sel = selectors.DefaultSelector()
    period = 1.0 / a.rate
    rng = random.Random(1)
    robots = {"r1": Conn(sel, a.port, "r1"), "r2": Conn(sel, a.port, "r2")}
    others = []  # idle and garbage connections
    sent = {"r1": {}, "r2": {}}  # seq -> send time of each valid state
    answered = {}  # seq -> decision count (cycle lines heard by r2)
    rtt_s = []
    decisions = {}  # "GO" or "STOP <reason>" of cycle lines
    fault_lines = {}  # reason of fault lines
    close_lines = {}  # CLOSE reasons heard by the other connections
    injected = {}
    stalled_until = 0.0
    nan_pending = False
    resumed_after_gap = False
    r1_down_since = None  # disconnect: r1 stopped, waiting for its last cycle's answer
    r1_last_seq = -1
    reconnects = 0
    reconnects_answered = 0
    awaiting_reconnect_answer = False
    reset_at = None
    rss_start = fds_start = None
    kinds = ["malformed", "nan", "binary_garbage", "stall", "idle_flood", "disconnect"]
    next_fault = 2.0
    fault_index = 0

    # A slow sway around a clear pose (row 0 of data/trajectories/safe_s6.csv): the decisions are
    # GO unless a fault latched the service.
    base = {"r1": [1.682, 0.725, 0.521, -1.823, 0.507, -1.556],
            "r2": [0.764, 0.920, 0.109, -0.084, -0.333, 2.352]}

    def joints(robot, seq):
        t = seq * period
        return [q + 0.05 * math.sin(2 * math.pi * 0.2 * t + j) for j, q in enumerate(base[robot])]

    def idle_flood():
        for _ in range(a.idle_connections):
            try:
                others.append(Conn(sel, a.port, "idle"))
            except OSError:
                pass

    def state(robot, seq, q):
        return (f"{robot} {seq} {seq * period!r} " + " ".join(repr(v) for v in q) + "\n").encode()

    def handle(conn, line):
        nonlocal reconnects_answered, awaiting_reconnect_answer
        if conn.role not in ("r1", "r2"):
            if line.startswith("CLOSE "):
                reason = line.split()[1]
                close_lines[reason] = close_lines.get(reason, 0) + 1
            return
        fields = line.split()
        if len(fields) < 2 or fields[0] not in ("GO", "STOP"):
            return
        if conn.role == "r1" and awaiting_reconnect_answer:
            reconnects_answered += 1
            awaiting_reconnect_answer = False
        if conn.role != "r2":
            return
        seq = round(float(fields[1]) / period) if fields[1] != "nan" else -1
        reason = fields[2] if len(fields) > 2 else ""
        if fields[0] == "STOP" and reason not in CYCLE_REASONS:
            fault_lines[reason] = fault_lines.get(reason, 0) + 1
            return
        key = "GO" if fields[0] == "GO" else "STOP " + reason
        decisions[key] = decisions.get(key, 0) + 1
        answered[seq] = answered.get(seq, 0) + 1
        if seq in sent["r1"] and seq in sent["r2"]:
            rtt_s.append(time.monotonic() - max(sent["r1"][seq], sent["r2"][seq]))

    t0 = time.monotonic()
    seq = 0
    end = t0 + a.duration
    while True:
        now = time.monotonic()
        due = t0 + seq * period
        if now >= due:
            if now >= end:
                break
            elapsed = now - t0
            if rss_start is None and elapsed >= 1.0:
                rss_start, fds_start = proc_rss_kib(a.pid), proc_fds(a.pid)
            # Fault injection.
            if elapsed >= next_fault and r1_down_since is None:
                kind = kinds[fault_index % len(kinds)]
                fault_index += 1
                next_fault = elapsed + a.fault_every
                injected[kind] = injected.get(kind, 0) + 1
                if kind == "malformed":
                    robots["r1"].send(b"r1 garbage line\n")
                elif kind == "binary_garbage":
                    g = Conn(sel, a.port, "garbage")
                    noise = [b for b in range(256) if b != 10]
                    g.send(bytes(rng.choice(noise) for _ in range(2000)) + b"\n")
                    others.append(g)
                elif kind == "nan":
                    nan_pending = True
                elif kind == "stall":
                    stalled_until = now + 3 * a.stale_after
                elif kind == "idle_flood":
                    idle_flood()
                elif kind == "disconnect":
                    r1_down_since = now
                if kind != "disconnect":
                    reset_at = now + 0.3
            # r1: going down (its last cycle answered first, so that no cycle both robots sent
            # is cut by the close), down, stalled (its rows skipped, as a sensor clock goes on),
            # sending a NaN once, or sending.
            q1 = joints("r1", seq)
            if r1_down_since is not None:
                if not robots["r1"].closed:
                    if r1_last_seq in answered or now - r1_down_since > 1.0:
                        robots["r1"].close()
                        r1_down_since = now
                        # While r1 is away, idle connections fill every slot: the ones beyond
                        # evict the oldest idle ones, and so does r1 when it returns.
                        injected["idle_flood_while_r1_away"] = (
                            injected.get("idle_flood_while_r1_away", 0) + 1)
                        idle_flood()
                elif now - r1_down_since > 0.2:
                    robots["r1"] = Conn(sel, a.port, "r1")
                    reconnects += 1
                    awaiting_reconnect_answer = True
                    robots["r1"].send(b"RESET\n")
                    r1_down_since = None
            elif now < stalled_until:
                resumed_after_gap = True
            elif nan_pending:
                nan_pending = False
                robots["r1"].send(state("r1", seq, q1[:1] + [float("nan")] + q1[2:]))
            elif robots["r1"].send(state("r1", seq, q1)):
                # The first state after a stall skips sequence numbers: a `sequence` fault, not a
                # state the server accepts.
                if not resumed_after_gap:
                    sent["r1"][seq] = time.monotonic()
                resumed_after_gap = False
                r1_last_seq = seq
            if robots["r2"].send(state("r2", seq, joints("r2", seq))):
                sent["r2"][seq] = time.monotonic()
            if reset_at is not None and now >= reset_at:
                robots["r2"].send(b"RESET\n")
                reset_at = None
            seq += 1
            continue
        for key, _ in sel.select(timeout=max(0.0, due - now)):
            conn = key.data
            for line in conn.read_lines():
                handle(conn, line)
        others = [c for c in others if not c.closed]

    # Drain the answers to the last cycles, then measure the server at rest (idle ones closed).
    drain_end = time.monotonic() + 1.0
    while time.monotonic() < drain_end:
        for key, _ in sel.select(timeout=0.05):
            for line in key.data.read_lines():
                handle(key.data, line)
    for c in others:
        c.close()
    time.sleep(0.5)
    rss_end, fds_end = proc_rss_kib(a.pid), proc_fds(a.pid)

    both = sorted(set(sent["r1"]) & set(sent["r2"]))
    unanswered = [s for s in both if answered.get(s, 0) == 0]
    duplicated = [s for s, n in answered.items() if n > 1]
    rtt_s.sort()
    summary = {
        "duration_s": a.duration, "rate_hz": a.rate, "cycles_sent": seq,
        "cycles_both_valid": len(both), "cycles_answered": len(answered),
        "unanswered": len(unanswered), "first_unanswered": unanswered[:10],
        "duplicated": len(duplicated),
        "faults_injected": injected, "decisions": decisions, "fault_stops": fault_lines,
        "close_lines": close_lines, "reconnects": reconnects,
        "reconnects_answered": reconnects_answered,
        "rss_kib_start": rss_start, "rss_kib_end": rss_end,
        "fds_start": fds_start, "fds_end": fds_end,
        "client_rtt_us": {"count": len(rtt_s), "p50": percentile(rtt_s, 50) * 1e6,
                          "p99": percentile(rtt_s, 99) * 1e6,
                          "max": (rtt_s[-1] * 1e6) if rtt_s else float("nan")},
    }
    with open(a.out, "w") as f:
        json.dump(summary, f, indent=1)
    for c in robots.values():
        c.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
