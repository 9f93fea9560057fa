#!/usr/bin/env python3
"""Scalar V/f (constant volts per hertz) start of the derricking drive over crane-hil.

The supply frequency ramps linearly from 0 to f_target = p·ω_target/(2π) over the ramp time;
the voltage amplitude follows U = U_boost + (U_rated − U_boost)·f/f_rated (U_rated = √2·380/√3,
f_rated = 50 Hz), capped at U_rated; the electrical angle is integrated with the plant's control
period and the command is u_α = U cos θ, u_β = U sin θ with ENABLE. An open-loop V/f drive runs
below the commanded synchronous speed by the slip its load needs.

The drive that is not controlled gets a disabled command (inverter off, brake engaged);
`--slewing` runs the slewing drive with the same profile too. The run ends when the plant
publishes its FINAL state (not answered) or at `--until` simulated seconds (the last state is
answered with both drives disabled).

    pip install ./python          # the crane_hil package (once)
    cargo run --release -p crane-plant -- serve --instance py --duration 10
    python3 examples/python/vf_controller.py --instance py
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import signal
import sys
import time

sys.dont_write_bytecode = True  # keep the source tree free of __pycache__

try:
    import crane_hil as ch  # noqa: E402
except ImportError as e:
    print(
        f"error: {e}: install the crane_hil package (pip install ./python from the "
        "repository root)",
        file=sys.stderr,
    )
    sys.exit(2)

U_RATED_V = math.sqrt(2.0) * 380.0 / math.sqrt(3.0)  # phase peak of the 380 V grid
F_RATED_HZ = 50.0


class VfProfile:
    """Frequency ramp, voltage law and angle integration of one drive."""

    def __init__(self, pole_pairs: int, target_speed: float, ramp_time: float, boost: float):
        self.f_target = pole_pairs * target_speed / (2.0 * math.pi)
        self.ramp_time = ramp_time
        self.boost = boost
        self.theta = 0.0
        self.f_prev = 0.0
        self.k_prev: int | None = None

    def frequency(self, t: float) -> float:
        if self.ramp_time <= 0.0 or t >= self.ramp_time:
            return self.f_target
        return self.f_target * max(t, 0.0) / self.ramp_time

    def amplitude(self, f: float) -> float:
        u = self.boost + (U_RATED_V - self.boost) * abs(f) / F_RATED_HZ
        return min(u, U_RATED_V)

    def command(self, k: int, t: float, period_s: float) -> ch.DriveCommand:
        """The command of period k (at time t since the start of the ramp)."""
        if self.k_prev is not None:
            # The previous frequency was applied over the periods since the previous state.
            self.theta += 2.0 * math.pi * self.f_prev * (k - self.k_prev) * period_s
            self.theta = math.remainder(self.theta, 2.0 * math.pi)
        f = self.frequency(t)
        self.f_prev, self.k_prev = f, k
        u = self.amplitude(f)
        # The voltage is held over the period: aim at the angle of its midpoint.
        th = self.theta + math.pi * f * period_s
        return ch.DriveCommand.enabled(u * math.cos(th), u * math.sin(th))


class DriveStats:
    """Extremes and the final values of one drive over the run."""

    def __init__(self, window: int):
        self.max_current_a = 0.0
        self.max_phase_current_a = 0.0
        self.max_torque_nm = 0.0
        self.recent_speed: collections.deque[float] = collections.deque(maxlen=max(window, 1))
        self.tripped_states = 0
        self.last: ch.DriveState | None = None

    def add(self, d: ch.DriveState) -> None:
        i = d.current_magnitude_a
        if i > self.max_current_a:
            self.max_current_a = i
        ip = max(abs(d.i_a_a), abs(d.i_b_a), abs(d.i_c_a))
        if ip > self.max_phase_current_a:
            self.max_phase_current_a = ip
        tq = abs(d.torque_nm)
        if tq > self.max_torque_nm:
            self.max_torque_nm = tq
        self.recent_speed.append(d.encoder_speed_rad_s)
        if d.is_tripped:
            self.tripped_states += 1
        self.last = d

    def summary(self) -> dict:
        d = self.last or ch.DriveState()
        n = len(self.recent_speed)
        return {
            "final_encoder_speed_rad_s": d.encoder_speed_rad_s,
            "mean_encoder_speed_rad_s": (sum(self.recent_speed) / n) if n else 0.0,
            "mean_window_states": n,
            "final_rotor_speed_rad_s": d.rotor_speed_rad_s,
            "final_torque_nm": d.torque_nm,
            "final_current_a": math.hypot(d.i_alpha_a, d.i_beta_a),
            "max_current_a": self.max_current_a,
            "max_phase_current_a": self.max_phase_current_a,
            "max_torque_nm": self.max_torque_nm,
            "tripped_states": self.tripped_states,
            "status": d.status,
            "status_name": d.status_code.name,
            "fault": d.fault,
            "fault_name": d.fault_code.name,
        }


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--instance", default=ch.DEFAULT_INSTANCE, help="plant instance name")
    p.add_argument("--root-path", default=None, metavar="DIR",
                   help="root directory of the instances (default: $CRANE_HIL_ROOT, else "
                        "$XDG_RUNTIME_DIR/crane-hil, else /tmp/crane-hil-<uid>)")
    p.add_argument("--target-speed", type=float, default=90.0,
                   help="target motor speed [rad/s] (synchronous speed at the end of the ramp)")
    p.add_argument("--ramp-time", type=float, default=3.0, help="frequency ramp time [s]")
    p.add_argument("--boost-voltage", type=float, default=25.0,
                   help="voltage amplitude at 0 Hz [V]")
    p.add_argument("--until", type=float, default=None,
                   help="stop at this simulated time [s] (default: until the plant stops)")
    p.add_argument("--mean-window", type=float, default=1.0,
                   help="report the mean encoder speed over the last this many simulated s")
    p.add_argument("--slewing", action="store_true",
                   help="run the slewing drive with the same V/f profile too")
    p.add_argument("--connect-timeout", type=float, default=5.0,
                   help="wait this long for the plant at connect [s, wall time]")
    p.add_argument("--state-timeout", type=float, default=2.0,
                   help="the plant is declared gone after this long without a state [s]")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    a = p.parse_args(argv)
    for name in ("target_speed", "ramp_time", "boost_voltage"):
        v = getattr(a, name)
        if not math.isfinite(v):
            p.error(f"--{name.replace('_', '-')} {v} is not a finite number")
    if not (math.isfinite(a.mean_window) and a.mean_window > 0.0):
        p.error(f"--mean-window {a.mean_window} is invalid: expected a time in s > 0")
    if a.ramp_time < 0.0:
        p.error(f"--ramp-time {a.ramp_time} is invalid: expected a time in s >= 0")
    if not 0.0 <= a.boost_voltage <= U_RATED_V:
        p.error(f"--boost-voltage {a.boost_voltage} is invalid: expected 0..{U_RATED_V:.1f} V")
    return a


def run(a: argparse.Namespace) -> int:
    stop = {"flag": False}

    def on_signal(_sig, _frame):
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    try:
        conn = ch.PlantConnection.connect(
            a.instance, timeout=a.connect_timeout, root=a.root_path
        )
    except ch.ConnectError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    try:
        return control_loop(conn, a, stop)
    except ch.PlantGone as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    finally:
        conn.close()


def control_loop(conn: ch.PlantConnection, a: argparse.Namespace, stop: dict) -> int:
    info = conn.info
    period = info.control_period_s
    derrick = VfProfile(info.derricking.pole_pairs, a.target_speed, a.ramp_time, a.boost_voltage)
    slew = (
        VfProfile(info.slewing.pole_pairs, a.target_speed, a.ramp_time, a.boost_voltage)
        if a.slewing
        else None
    )
    window = round(a.mean_window / period)
    stats = {"slewing": DriveStats(window), "derricking": DriveStats(window)}
    if not a.json:
        print(
            f"connected to {a.instance!r} (plant pid {info.plant_pid}, "
            f"{ch.ClockMode(info.clock_mode).name.lower()}, "
            f"wait {ch.WaitMode(info.wait_mode).name.lower()}, "
            f"period {period * 1e6:.0f} us); V/f to {a.target_speed} rad/s = "
            f"{derrick.f_target:.2f} Hz in {a.ramp_time} s, boost {a.boost_voltage} V",
            file=sys.stderr,
        )

    periods = missed = clamped = 0
    response_ns: list[int] = []
    last = None
    t0 = None
    reason = "interrupted"
    wall0 = time.monotonic()
    next_print = 0.0
    disabled = ch.DriveCommand.disabled
    while True:
        st = conn.receive(a.state_timeout)
        if st.is_paused and not st.is_final:
            if not stop["flag"]:
                continue  # paused: nothing to answer (docs/protocol.md 8.9)
            if last is not None:
                break  # interrupted while the plant is paused
        if t0 is None:
            t0 = st.sim_time_s
        stats["slewing"].add(st.slewing)
        stats["derricking"].add(st.derricking)
        if st.is_final:
            last = st
            reason = "plant-stopped"  # the plant's last state: not answered
            break
        if last is not None:
            missed += max(st.period_index - last.period_index - 1, 0)
        if st.derricking.command_flags & ch.CommandFlags.CLAMPED:
            clamped += 1
        limit = a.until is not None and st.sim_time_s >= a.until
        stopping = limit or stop["flag"]
        cmd = ch.ControllerCommand(answers_period=st.period_index)
        if stopping:
            cmd.slewing, cmd.derricking = disabled(), disabled()
        else:
            t = st.sim_time_s - t0
            cmd.derricking = derrick.command(st.period_index, t, period)
            cmd.slewing = slew.command(st.period_index, t, period) if slew else disabled()
        conn.send(cmd)
        response_ns.append(cmd.send_monotonic_ns - st.publish_monotonic_ns)
        periods += 1
        last = st
        if not a.json and st.sim_time_s >= next_print:
            d = st.derricking
            print(
                f"t={st.sim_time_s:6.2f} s  f={derrick.f_prev:5.2f} Hz  "
                f"speed={d.encoder_speed_rad_s:7.2f} rad/s  "
                f"|i|={d.current_magnitude_a:6.2f} A  "
                f"torque={d.torque_nm:7.2f} N*m  {d.status_code.name}",
                file=sys.stderr,
            )
            next_print = st.sim_time_s + 0.5
        if stopping:
            reason = "limit" if limit else "interrupted"
            break

    wall = time.monotonic() - wall0
    response_ns.sort()

    def q(p: float) -> int:
        return response_ns[min(int(p * len(response_ns)), len(response_ns) - 1)] if response_ns else 0

    der = stats["derricking"].summary()
    summary = {
        "instance": a.instance,
        "stop_reason": reason,
        "periods": periods,
        "missed_periods": missed,
        "last_period": last.period_index,
        "sim_time_s": last.sim_time_s,
        "wall_s": wall,
        "target_speed_rad_s": a.target_speed,
        "f_target_hz": derrick.f_target,
        "ramp_time_s": a.ramp_time,
        "boost_voltage_v": a.boost_voltage,
        "mean_window_s": a.mean_window,
        "final_derricking_encoder_speed_rad_s": der["final_encoder_speed_rad_s"],
        "mean_derricking_encoder_speed_rad_s": der["mean_encoder_speed_rad_s"],
        "max_derricking_current_a": der["max_current_a"],
        "max_derricking_torque_nm": der["max_torque_nm"],
        "status": der["status"],
        "fault": der["fault"],
        "derricking_clamped_periods": clamped,
        "response_p50_ns": q(0.5),
        "response_p99_ns": q(0.99),
        "derricking": der,
        "slewing": stats["slewing"].summary(),
    }
    if a.json:
        print(json.dumps(summary))
    else:
        print(
            f"{reason}: {periods} periods answered ({missed} missed) in {wall:.2f} s wall; "
            f"derricking: speed {der['final_encoder_speed_rad_s']:.2f} rad/s "
            f"(mean of the last {a.mean_window:g} s {der['mean_encoder_speed_rad_s']:.2f}), "
            f"max |i| {der['max_current_a']:.2f} A, max |torque| {der['max_torque_nm']:.2f} N*m, "
            f"{der['status_name']}, fault {der['fault_name']}; "
            f"publish->send p50 {q(0.5) / 1000:.1f} us p99 {q(0.99) / 1000:.1f} us",
            file=sys.stderr,
        )
    return 0


def main(argv=None) -> int:
    return run(parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
