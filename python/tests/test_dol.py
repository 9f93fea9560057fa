"""docs/protocol.md's direct-on-line formula, followed from Python in lockstep, reproduces
`crane-plant simulate` (the plant's own grid source) bit for bit, trace of every plant step."""

from __future__ import annotations

import math
import subprocess

import crane_hil as ch
from crane_hil.testing import plant_binary

DURATION_S = "0.2"


def grid_voltage(info: ch.PlantInfo, t_s: float, direction: float) -> ch.DriveCommand:
    # Exactly the f64 expressions of docs/protocol.md 8.13: any other order of operations
    # (e.g. sqrt(2)/sqrt(3), or d·(ω·t) instead of (d·ω)·t) changes the last bits.
    u_m = info.grid_line_voltage_v * math.sqrt(2.0 / 3.0)
    omega = 2.0 * math.pi * info.grid_frequency_hz
    speed = direction * omega
    return ch.DriveCommand.rotating_phasor(u_m, speed * t_s, speed)


def test_dol_lockstep_reproduces_simulate_bit_for_bit(crane_plant, tmp_path):
    sim, hil = tmp_path / "sim.csv", tmp_path / "hil.csv"
    trace = ["--duration", DURATION_S, "--trace-rate", "20000", "--trace"]
    subprocess.run([plant_binary(), "simulate", *trace, str(sim)], check=True,
                   capture_output=True)
    plant = crane_plant(*trace, str(hil))
    with plant.connect() as conn:
        info = conn.info
        assert (info.grid_line_voltage_v, info.grid_frequency_hz) == (380.0, 50.0)
        while True:
            st = conn.receive(timeout=300.0)
            if st.is_final:
                break
            if st.is_paused:
                continue
            cmd = ch.ControllerCommand(answers_period=st.period_index)
            cmd.slewing = grid_voltage(info, st.sim_time_s, info.slewing.grid_direction)
            cmd.derricking = grid_voltage(info, st.sim_time_s, info.derricking.grid_direction)
            conn.send(cmd)
    assert plant.wait() == 0, plant.stderr
    a, b = sim.read_text().splitlines(), hil.read_text().splitlines()
    assert len(a) == len(b) > 4000
    first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    assert first is None, f"traces differ first at line {first}:\n{a[first]}\n{b[first]}"
