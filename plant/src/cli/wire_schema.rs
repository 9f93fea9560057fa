//! `crane-plant wire-schema`: the wire contract as data (payload layouts from `offset_of!` /
//! `size_of`, iceoryx2 type names, every constant table), for generating other languages'
//! views of it (`python/tools/gen_wire.py` writes the Python package's `_wire.py` from it).

use crane_controller_sdk::wire::schema::{self, ConstValue};
use serde_json::{json, Value};

/// Version of the JSON document's own format (not the protocol's).
pub const SCHEMA_FORMAT: u32 = 1;

/// Arguments of `wire-schema`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON (the machine-readable form: `schema_format`, `protocol_version`, `structs`
    /// with `fields` [bytes], `constant_groups`) instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.json {
        println!("{}", serde_json::to_string_pretty(&schema_json())?);
    } else {
        print!("{}", schema_text());
    }
    Ok(())
}

fn value_json(v: ConstValue) -> Value {
    match v {
        ConstValue::Int(i) => json!(i),
        ConstValue::Str(s) => json!(s),
    }
}

/// The whole contract as one JSON document.
pub fn schema_json() -> Value {
    let structs: Vec<Value> = schema::layouts()
        .iter()
        .map(|s| {
            let fields: Vec<Value> = s
                .fields
                .iter()
                .map(|f| json!({"name": f.name, "type": f.ty, "offset": f.offset, "size": f.size}))
                .collect();
            json!({
                "name": s.name,
                "type_name": s.type_name,
                "size": s.size,
                "align": s.align,
                "fields": fields,
            })
        })
        .collect();
    let groups: Vec<Value> = schema::constant_groups()
        .iter()
        .map(|g| {
            let constants: Vec<Value> = g
                .constants
                .iter()
                .map(|c| json!({"name": c.name, "value": value_json(c.value)}))
                .collect();
            json!({
                "module": g.module,
                "kind": g.kind.as_str(),
                "used_in": g.used_in,
                "constants": constants,
            })
        })
        .collect();
    json!({
        "schema_format": SCHEMA_FORMAT,
        "protocol_version": crane_controller_sdk::wire::PROTOCOL_VERSION,
        "structs": structs,
        "constant_groups": groups,
    })
}

/// The same as text: one block per struct, then the constants.
fn schema_text() -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "crane-hil wire protocol {} (offsets and sizes in bytes)",
        crane_controller_sdk::wire::PROTOCOL_VERSION
    );
    for s in schema::layouts() {
        let _ = writeln!(
            out,
            "\n{} ({}, {} bytes, align {})",
            s.name, s.type_name, s.size, s.align
        );
        for f in &s.fields {
            let _ = writeln!(
                out,
                "  {:>4} {:>4}  {:<15} {}",
                f.offset, f.size, f.ty, f.name
            );
        }
    }
    for g in schema::constant_groups() {
        let _ = writeln!(out, "\n{} ({})", g.module, g.kind.as_str());
        for (path, v) in g.paths() {
            let v = match v {
                ConstValue::Int(i) => i.to_string(),
                ConstValue::Str(s) => format!("{s:?}"),
            };
            let _ = writeln!(out, "  {path} = {v}");
        }
    }
    out
}
