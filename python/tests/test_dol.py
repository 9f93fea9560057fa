"""docs/protocol.md's direct-on-line formula, followed from Python in lockstep, reproduces
`crane-plant simulate` (the plant's own grid source) bit for bit, trace of every plant step."""

from __future__ import annotations

import math
import subprocess

import crane_hil as ch
from crane_hil.testing import plant_binary

DURATION_S = "0.2"
# The default [grid] parameters of the plant.
LINE_VOLTAGE_V = 380.0
FREQUENCY_HZ = 50.0
DIRECTIONS = {"slewing": 1.0, "derricking": 1.0}


def grid_voltage(t_s: float, direction: float) -> ch.DriveCommand:
    # Exactly the f64 expressions of docs/protocol.md ("Direct-on-line"): any other order of
    # operations (e.g. sqrt(2)/sqrt(3), or the period's midpoint) changes the last bits.
    u_m = LINE_VOLTAGE_V * math.sqrt(2.0 / 3.0)
    omega = 2.0 * math.pi * FREQUENCY_HZ
    th = omega * t_s
    return ch.DriveCommand.enabled(u_m * math.cos(th), direction * u_m * math.sin(th))


def test_dol_lockstep_reproduces_simulate_bit_for_bit(crane_plant, tmp_path):
    sim, hil = tmp_path / "sim.csv", tmp_path / "hil.csv"
    trace = ["--duration", DURATION_S, "--trace-rate", "20000", "--trace"]
    subprocess.run([plant_binary(), "simulate", *trace, str(sim)], check=True,
                   capture_output=True)
    plant = crane_plant(*trace, str(hil))
    with plant.connect() as conn:
        while True:
            st = conn.receive(timeout=300.0)
            if st.is_final:
                break
            if st.is_paused:
                continue
            cmd = ch.ControllerCommand(answers_period=st.period_index)
            cmd.slewing = grid_voltage(st.sim_time_s, DIRECTIONS["slewing"])
            cmd.derricking = grid_voltage(st.sim_time_s, DIRECTIONS["derricking"])
            conn.send(cmd)
    assert plant.wait() == 0, plant.stderr
    a, b = sim.read_text().splitlines(), hil.read_text().splitlines()
    assert len(a) == len(b) > 4000
    first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    assert first is None, f"traces differ first at line {first}:\n{a[first]}\n{b[first]}"
