//! `docs/protocol.md` and the wire contract cannot drift apart: every layout table of the
//! document is checked against the Rust payloads (offsets, sizes, types, field order and
//! completeness, iceoryx2 type names, total sizes and alignments), the type-name table against
//! the payload structs, and every constant table against the Rust constants.
//!
//! Document format parsed here:
//! - a layout section starts with a heading line
//!   `### <Struct> (<iceoryx2 type name>, <size> bytes, align <align>)`, followed (after optional
//!   prose) by a table `| offset | size | type | field | unit | meaning |`;
//! - a constant row is any table row whose first cell is a back-quoted path containing `::`
//!   (e.g. `` `status::OFF` ``) and whose second cell is a decimal integer or a back-quoted
//!   string;
//! - the type-name table is the table with the header `| struct | iceoryx2 type name |
//!   size [bytes] | ... |`: one row per payload struct (back-quoted struct, back-quoted type
//!   name, size).
use crane_controller_sdk::wire::schema::{self, ConstValue, StructLayout};
use std::collections::BTreeMap;

const DOC_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md");

/// The payload layouts as the code defines them (`wire::schema`, from `offset_of!`/`size_of`).
fn code_layouts() -> Vec<StructLayout> {
    schema::layouts()
}

/// A constant's value.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Value {
    Int(u64),
    Str(String),
}

/// Every constant of the code (`wire::schema`) by its path (`status::OFF`).
fn code_constants() -> Vec<(String, Value)> {
    schema::constant_groups()
        .iter()
        .flat_map(|g| g.paths().collect::<Vec<_>>())
        .map(|(path, v)| {
            let v = match v {
                ConstValue::Int(i) => Value::Int(i),
                ConstValue::Str(s) => Value::Str(s.to_string()),
            };
            (path, v)
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Parsing the document
// ---------------------------------------------------------------------------------------------

/// A layout table row of the document.
#[derive(Debug)]
struct DocRow {
    line: usize,
    offset: usize,
    size: usize,
    ty: String,
    field: String,
}

/// A layout section of the document.
#[derive(Debug)]
struct DocLayout {
    line: usize,
    type_name: String,
    size: usize,
    align: usize,
    rows: Vec<DocRow>,
}

fn strip_ticks(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('`')
        .and_then(|r| r.strip_suffix('`'))
        .unwrap_or(s)
}

fn is_ticked(s: &str) -> bool {
    let s = s.trim();
    s.len() >= 2 && s.starts_with('`') && s.ends_with('`')
}

/// The cells of a table line (`| a | b |` → `["a", "b"]`), or `None` if it is no table line.
fn cells(line: &str) -> Option<Vec<String>> {
    let t = line.trim();
    let inner = t.strip_prefix('|')?;
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    Some(inner.split('|').map(|c| c.trim().to_string()).collect())
}

fn is_separator(cells: &[String]) -> bool {
    cells
        .iter()
        .all(|c| !c.is_empty() && c.chars().all(|ch| matches!(ch, '-' | ':' | ' ')))
}

/// `### Name (type.name, 123 bytes, align 8)` → (Name, type.name, 123, 8).
fn parse_layout_heading(line: &str) -> Option<Result<(String, String, usize, usize), String>> {
    let rest = line.strip_prefix("### ")?;
    let (name, paren) = rest.split_once(" (")?;
    let inner = paren.trim_end().strip_suffix(')')?;
    if !inner.contains(" bytes") {
        return None;
    }
    let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
    let bad = || format!("malformed layout heading {line:?}");
    if parts.len() != 3 {
        return Some(Err(bad()));
    }
    let size = parts[1].strip_suffix(" bytes").and_then(|n| n.parse().ok());
    let align = parts[2].strip_prefix("align ").and_then(|n| n.parse().ok());
    Some(match (size, align) {
        (Some(size), Some(align)) => {
            Ok((name.trim().to_string(), parts[0].to_string(), size, align))
        }
        _ => Err(bad()),
    })
}

const LAYOUT_HEADER: [&str; 6] = ["offset", "size", "type", "field", "unit", "meaning"];

/// All layout sections by struct name; format errors go to `errors`.
fn parse_layouts(doc: &str, errors: &mut Vec<String>) -> BTreeMap<String, DocLayout> {
    let lines: Vec<&str> = doc.lines().collect();
    let mut out = BTreeMap::new();
    let mut i = 0;
    while i < lines.len() {
        let heading = match parse_layout_heading(lines[i]) {
            None => {
                i += 1;
                continue;
            }
            Some(Err(e)) => {
                errors.push(format!("line {}: {e}", i + 1));
                i += 1;
                continue;
            }
            Some(Ok(h)) => h,
        };
        let (name, type_name, size, align) = heading;
        let heading_line = i + 1;
        i += 1;
        // Skip prose up to the table; the table must come before the next heading.
        while i < lines.len() && !lines[i].trim_start().starts_with('|') {
            if lines[i].starts_with('#') {
                break;
            }
            i += 1;
        }
        let mut table = Vec::new();
        while i < lines.len() {
            match cells(lines[i]) {
                Some(c) => table.push((i + 1, c)),
                None => break,
            }
            i += 1;
        }
        if table.len() < 2 {
            errors.push(format!("line {heading_line}: layout {name} has no table"));
            continue;
        }
        let header: Vec<String> = table[0].1.iter().map(|c| c.to_lowercase()).collect();
        if header != LAYOUT_HEADER {
            errors.push(format!(
                "line {}: layout {name}: table header {:?}, expected {:?}",
                table[0].0, table[0].1, LAYOUT_HEADER
            ));
        }
        if !is_separator(&table[1].1) {
            errors.push(format!(
                "line {}: layout {name}: second table line is no separator",
                table[1].0
            ));
        }
        let mut rows = Vec::new();
        for (line, c) in &table[2..] {
            if c.len() != LAYOUT_HEADER.len() {
                errors.push(format!(
                    "line {line}: layout {name}: {} cells, expected {}",
                    c.len(),
                    LAYOUT_HEADER.len()
                ));
                continue;
            }
            let num = |s: &str, what: &str, errors: &mut Vec<String>| {
                strip_ticks(s).parse::<usize>().unwrap_or_else(|_| {
                    errors.push(format!(
                        "line {line}: layout {name}: {what} {s:?} is no number"
                    ));
                    usize::MAX
                })
            };
            let offset = num(&c[0], "offset", errors);
            let size = num(&c[1], "size", errors);
            rows.push(DocRow {
                line: *line,
                offset,
                size,
                ty: strip_ticks(&c[2]).to_string(),
                field: strip_ticks(&c[3]).to_string(),
            });
        }
        let layout = DocLayout {
            line: heading_line,
            type_name,
            size,
            align,
            rows,
        };
        if let Some(prev) = out.insert(name.clone(), layout) {
            errors.push(format!(
                "line {heading_line}: layout {name} documented twice (also line {})",
                prev.line
            ));
        }
    }
    out
}

/// All constant rows: (line, name, value).
fn parse_constants(doc: &str, errors: &mut Vec<String>) -> Vec<(usize, String, Value)> {
    let mut out = Vec::new();
    for (i, line) in doc.lines().enumerate() {
        let Some(c) = cells(line) else { continue };
        if c.len() < 2 || !is_ticked(&c[0]) || !strip_ticks(&c[0]).contains("::") {
            continue;
        }
        let name = strip_ticks(&c[0]).to_string();
        let value = if is_ticked(&c[1]) {
            Value::Str(strip_ticks(&c[1]).to_string())
        } else if let Ok(v) = c[1].parse::<u64>() {
            Value::Int(v)
        } else {
            errors.push(format!(
                "line {}: constant {name}: value {:?} is neither a number nor `text`",
                i + 1,
                c[1]
            ));
            continue;
        };
        out.push((i + 1, name, value));
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------------

fn read_doc() -> String {
    std::fs::read_to_string(DOC_PATH).unwrap_or_else(|e| panic!("cannot read {DOC_PATH}: {e}"))
}

fn check_layout(code: &StructLayout, doc: &DocLayout, errors: &mut Vec<String>) {
    let name = code.name;
    let mut err = |line: usize, msg: String| errors.push(format!("line {line}: {name}: {msg}"));
    if doc.type_name != code.type_name {
        err(
            doc.line,
            format!(
                "type name {:?} in the doc, {:?} in the code",
                doc.type_name, code.type_name
            ),
        );
    }
    if doc.size != code.size {
        err(
            doc.line,
            format!("{} bytes in the doc, size_of is {}", doc.size, code.size),
        );
    }
    if doc.align != code.align {
        err(
            doc.line,
            format!("align {} in the doc, align_of is {}", doc.align, code.align),
        );
    }
    // Every row against the code's field of that name.
    for row in &doc.rows {
        match code.fields.iter().find(|f| f.name == row.field) {
            None => err(row.line, format!("field {:?} does not exist", row.field)),
            Some(f) => {
                if row.offset != f.offset {
                    err(
                        row.line,
                        format!(
                            "{}: offset {} in the doc, offset_of is {}",
                            f.name, row.offset, f.offset
                        ),
                    );
                }
                if row.size != f.size {
                    err(
                        row.line,
                        format!(
                            "{}: size {} in the doc, size_of is {}",
                            f.name, row.size, f.size
                        ),
                    );
                }
                if row.ty != f.ty {
                    err(
                        row.line,
                        format!(
                            "{}: type {:?} in the doc, {:?} in the code",
                            f.name, row.ty, f.ty
                        ),
                    );
                }
            }
        }
    }
    // Every field of the code in the table, once, in declaration order.
    for f in &code.fields {
        let n = doc.rows.iter().filter(|r| r.field == f.name).count();
        if n != 1 {
            err(
                doc.line,
                format!("field {} appears {n} times in the table", f.name),
            );
        }
    }
    let doc_order: Vec<&str> = doc.rows.iter().map(|r| r.field.as_str()).collect();
    let code_order: Vec<&str> = code.fields.iter().map(|f| f.name).collect();
    if doc_order != code_order {
        err(
            doc.line,
            format!("field order {doc_order:?} in the doc, {code_order:?} in the code"),
        );
    }
    // The table itself: contiguous from 0 to the total size (no padding, nothing left out).
    let mut end = 0;
    for row in &doc.rows {
        if row.offset != end {
            err(
                row.line,
                format!(
                    "{} starts at {} but the previous field ends at {end}",
                    row.field, row.offset
                ),
            );
        }
        end = row.offset.saturating_add(row.size);
    }
    if end != doc.size {
        err(
            doc.line,
            format!(
                "the fields end at {end}, the heading says {} bytes",
                doc.size
            ),
        );
    }
}

#[test]
fn every_layout_table_matches_the_code() {
    let doc = read_doc();
    let mut errors = Vec::new();
    let doc_layouts = parse_layouts(&doc, &mut errors);
    let code = code_layouts();
    for c in &code {
        match doc_layouts.get(c.name) {
            Some(d) => check_layout(c, d, &mut errors),
            None => errors.push(format!(
                "{}: no layout section `### {} ({}, {} bytes, align {})`",
                c.name, c.name, c.type_name, c.size, c.align
            )),
        }
    }
    for (name, d) in &doc_layouts {
        if !code.iter().any(|c| c.name == name) {
            errors.push(format!("line {}: layout of unknown struct {name}", d.line));
        }
    }
    assert!(
        errors.is_empty(),
        "{DOC_PATH} disagrees with the code:\n  {}",
        errors.join("\n  ")
    );
}

#[test]
fn every_constant_table_matches_the_code() {
    let doc = read_doc();
    let mut errors = Vec::new();
    let documented = parse_constants(&doc, &mut errors);
    let code = code_constants();
    for (name, value) in &code {
        let hits: Vec<_> = documented.iter().filter(|(_, n, _)| n == name).collect();
        match hits.as_slice() {
            [] => errors.push(format!("constant {name} = {value:?} is not documented")),
            [(line, _, v)] => {
                if v != value {
                    errors.push(format!(
                        "line {line}: constant {name}: {v:?} in the doc, {value:?} in the code"
                    ));
                }
            }
            more => errors.push(format!(
                "constant {name} documented {} times (lines {:?})",
                more.len(),
                more.iter().map(|(l, _, _)| *l).collect::<Vec<_>>()
            )),
        }
    }
    for (line, name, _) in &documented {
        if !code.iter().any(|(n, _)| n == name) {
            errors.push(format!(
                "line {line}: constant {name} is not known to this test"
            ));
        }
    }
    assert!(
        errors.is_empty(),
        "{DOC_PATH} disagrees with the code:\n  {}",
        errors.join("\n  ")
    );
}

/// The rows of the type-name table (section 4): (line, struct, type name, size).
fn parse_type_name_table(
    doc: &str,
    errors: &mut Vec<String>,
) -> Vec<(usize, String, String, usize)> {
    let mut out = Vec::new();
    let mut in_table = false;
    for (i, line) in doc.lines().enumerate() {
        let Some(c) = cells(line) else {
            in_table = false;
            continue;
        };
        if c.len() >= 3 && c[0] == "struct" && c[1] == "iceoryx2 type name" {
            in_table = true;
            continue;
        }
        if !in_table || is_separator(&c) {
            continue;
        }
        match strip_ticks(&c[2]).parse::<usize>() {
            Ok(size) => out.push((
                i + 1,
                strip_ticks(&c[0]).to_string(),
                strip_ticks(&c[1]).to_string(),
                size,
            )),
            Err(_) => errors.push(format!(
                "line {}: type-name table: size {:?} is no number",
                i + 1,
                c[2]
            )),
        }
    }
    out
}

#[test]
fn the_type_name_table_lists_every_payload_struct() {
    let doc = read_doc();
    let mut errors = Vec::new();
    let rows = parse_type_name_table(&doc, &mut errors);
    let code = code_layouts();
    for c in &code {
        let hits: Vec<_> = rows.iter().filter(|r| r.1 == c.name).collect();
        match hits.as_slice() {
            [] => errors.push(format!("{} is missing from the type-name table", c.name)),
            [(line, _, type_name, size)] => {
                if *type_name != c.type_name || *size != c.size {
                    errors.push(format!(
                        "line {line}: {}: {type_name:?}, {size} bytes in the type-name table; \
                         {:?}, {} bytes in the code",
                        c.name, c.type_name, c.size
                    ));
                }
            }
            more => errors.push(format!(
                "{} listed {} times in the type-name table",
                c.name,
                more.len()
            )),
        }
    }
    for (line, name, _, _) in &rows {
        if !code.iter().any(|c| c.name == name) {
            errors.push(format!(
                "line {line}: type-name table lists unknown struct {name}"
            ));
        }
    }
    assert!(
        errors.is_empty(),
        "{DOC_PATH} disagrees with the code:\n  {}",
        errors.join("\n  ")
    );
}

#[test]
fn the_parser_sees_what_it_should() {
    // Guard against a parser that silently finds nothing.
    let doc = read_doc();
    let mut errors = Vec::new();
    let layouts = parse_layouts(&doc, &mut errors);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(layouts.len(), code_layouts().len());
    let rows: usize = layouts.values().map(|l| l.rows.len()).sum();
    let fields: usize = code_layouts().iter().map(|l| l.fields.len()).sum();
    assert_eq!(rows, fields);
    let constants = parse_constants(&doc, &mut errors);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(constants.len(), code_constants().len());
    let type_names = parse_type_name_table(&doc, &mut errors);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(type_names.len(), code_layouts().len());
}
