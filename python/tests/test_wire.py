"""The generated `_wire.py` against the Rust wire contract (`crane-plant wire-schema --json`):
fails on any drift of a struct's size, alignment or type name, of any field's name, order,
offset, size or type, or of any constant."""

from __future__ import annotations

import ctypes
import enum
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

import crane_hil as ch
from crane_hil import _wire
from crane_hil.testing import plant_binary

TOOLS = Path(__file__).resolve().parents[1] / "tools"

CTYPES = {"f64": ctypes.c_double, "u64": ctypes.c_uint64, "u32": ctypes.c_uint32}


@pytest.fixture(scope="module")
def schema() -> dict:
    binary = plant_binary()
    if binary is None:
        pytest.skip("crane-plant binary not found (set CRANE_PLANT or build it)")
    out = subprocess.run(
        [binary, "wire-schema", "--json"], check=True, capture_output=True, text=True
    )
    return json.loads(out.stdout)


def load_generator():
    spec = importlib.util.spec_from_file_location("gen_wire", TOOLS / "gen_wire.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["gen_wire"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_checked_in_module_is_what_the_schema_generates(schema):
    gen = load_generator()
    current = Path(_wire.__file__).read_text(encoding="utf-8")
    assert current == gen.generate(schema), (
        "python/crane_hil/_wire.py is stale: run `cargo run --release -q -p crane-plant -- "
        "wire-schema --json | python3 python/tools/gen_wire.py --schema -`"
    )


def test_every_struct_has_the_rust_layout_in_ctypes(schema):
    assert schema["protocol_version"] == ch.PROTOCOL_VERSION
    names = {s["name"] for s in schema["structs"]}
    python_structs = {c.__name__ for c in _wire.LAYOUT}
    assert names == python_structs, "structs missing or extra in _wire.py"
    for s in schema["structs"]:
        cls = getattr(ch, s["name"])
        assert cls.type_name() == s["type_name"], s["name"]
        assert ctypes.sizeof(cls) == s["size"], s["name"]
        assert ctypes.alignment(cls) == s["align"], s["name"]
        fields = [(n, t) for n, t in cls._fields_]
        assert [n for n, _ in fields] == [f["name"] for f in s["fields"]], s["name"]
        for (name, ctype), f in zip(fields, s["fields"]):
            d = getattr(cls, name)
            where = f"{s['name']}.{name}"
            assert (d.offset, d.size) == (f["offset"], f["size"]), where
            expected = CTYPES.get(f["type"]) or getattr(ch, f["type"])
            assert ctype is expected, f"{where}: {ctype} for Rust {f['type']}"


def test_every_constant_has_the_rust_value(schema):
    seen = 0
    for g in schema["constant_groups"]:
        for c in g["constants"]:
            if g["module"] in ("wire", "location"):
                got = getattr(ch, c["name"])
            else:
                cls = getattr(ch, "".join(p.capitalize() for p in g["module"].split("_")))
                got = getattr(cls, c["name"])
                if g["kind"] == "enum":
                    assert isinstance(got, enum.IntEnum)
                if g["kind"] == "flags":
                    assert isinstance(got, enum.IntFlag)
            assert got == c["value"], f"{g['module']}::{c['name']}"
            seen += 1
        if g["kind"] in ("enum", "flags"):
            cls = getattr(ch, "".join(p.capitalize() for p in g["module"].split("_")))
            assert len(cls.__members__) == len(g["constants"]), g["module"]
    assert seen > 50


def test_the_generator_refuses_an_unknown_type(schema):
    gen = load_generator()
    bad = json.loads(json.dumps(schema))
    bad["structs"][0]["fields"][0]["type"] = "i128"
    with pytest.raises(gen.SchemaError, match="i128"):
        gen.generate(bad)


def test_payloads_compare_bit_for_bit():
    a = ch.DriveCommand.enabled(1.0, -2.0)
    assert a == a.copy()
    assert a != ch.DriveCommand.enabled(1.0, 2.0)
    assert ch.DriveCommand.from_bytes(bytes(a)) == a
    assert a.is_enabled and not ch.DriveCommand.disabled().is_enabled
    assert ch.DriveCommand.fault_reset().flags == ch.DriveFlags.FAULT_RESET
    assert ch.DriveState(i_alpha_a=3.0, i_beta_a=4.0).current_magnitude_a == 5.0
    n = ctypes.sizeof(ch.DriveCommand)
    with pytest.raises(ValueError, match=f"takes {n} bytes"):
        ch.DriveCommand.from_bytes(b"\0" * (n - 1))


def test_command_constructors_select_their_mode() -> None:
    """Each constructor sets its mode, ENABLE and only its own fields (as the Rust ones)."""
    p = ch.DriveCommand.rotating_phasor(310.0, 0.25, 314.0)
    assert (p.mode, p.flags) == (ch.CommandMode.ROTATING_PHASOR, ch.DriveFlags.ENABLE)
    assert (p.phasor_amplitude_v, p.phasor_angle_rad, p.phasor_speed_rad_s) == (310.0, 0.25, 314.0)
    assert (p.u_alpha_v, p.u_beta_v, p.duty_a) == (0.0, 0.0, 0.0)
    d = ch.DriveCommand.duty_cycles(0.6, 0.5, 0.4)
    assert (d.mode, d.flags) == (ch.CommandMode.DUTY_CYCLES, ch.DriveFlags.ENABLE)
    assert (d.duty_a, d.duty_b, d.duty_c) == (0.6, 0.5, 0.4)
    assert d.phasor_amplitude_v == 0.0
    e = ch.DriveCommand.enabled(10.0, -5.0)
    assert (e.mode, e.u_alpha_v, e.u_beta_v) == (ch.CommandMode.ALPHA_BETA_HOLD, 10.0, -5.0)
