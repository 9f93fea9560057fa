//! Reading CSV traces back: the header's `name[unit]` columns are looked up by name, so a reader
//! works on any trace that has the columns it needs, whatever their order or what else it holds.
//! Rows are streamed, so a trace recorded at every plant step need not fit in memory.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};

/// Why a trace could not be read. Every variant names the file; row errors name the line
/// (1-based, the header is line 1) and the column.
#[derive(Debug, thiserror::Error)]
pub enum TraceReadError {
    /// Opening or reading the file failed.
    #[error("trace {path}: {source}")]
    Io {
        /// The trace file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("trace {path}: the file is empty (expected a header line of name[unit] columns)")]
    Empty {
        /// The trace file.
        path: PathBuf,
    },
    /// A column needed is not in the header.
    #[error("trace {path}, line 1: column `{column}` is missing from the header")]
    MissingColumn {
        /// The trace file.
        path: PathBuf,
        /// The column's full header name, e.g. `z_rate[m/s]`.
        column: String,
    },
    /// A header name occurs twice.
    #[error("trace {path}, line 1: column `{column}` occurs more than once in the header")]
    DuplicateColumn {
        /// The trace file.
        path: PathBuf,
        /// The repeated name.
        column: String,
    },
    /// A row has more or fewer fields than the header.
    #[error("trace {path}, line {line}: {found} fields, but the header has {expected} columns")]
    FieldCount {
        /// The trace file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Columns in the header.
        expected: usize,
        /// Fields in this row.
        found: usize,
    },
    /// A field is not a number.
    #[error("trace {path}, line {line}, column {index} `{column}`: `{text}` is not a number")]
    Number {
        /// The trace file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// 1-based column index.
        index: usize,
        /// The column's header name.
        column: String,
        /// The field as written.
        text: String,
    },
    /// The header is there but no row follows.
    #[error("trace {path}: the header has no data rows after it")]
    NoRows {
        /// The trace file.
        path: PathBuf,
    },
}

/// A trace file opened for reading: the header is parsed, the rows follow on demand.
pub struct TraceReader {
    path: PathBuf,
    header: Vec<String>,
    lines: std::io::Lines<BufReader<File>>,
    line: u64,
}

impl std::fmt::Debug for TraceReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TraceReader")
            .field("path", &self.path)
            .field("header", &self.header)
            .field("line", &self.line)
            .finish()
    }
}

impl TraceReader {
    /// Open `path` and parse its header line.
    pub fn open(path: &Path) -> Result<Self, TraceReadError> {
        let io = |source| TraceReadError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let mut lines = BufReader::with_capacity(1 << 20, file).lines();
        let first = match lines.next() {
            Some(l) => l.map_err(io)?,
            None => {
                return Err(TraceReadError::Empty {
                    path: path.to_path_buf(),
                })
            }
        };
        let first = first.trim_end_matches('\r');
        if first.trim().is_empty() {
            return Err(TraceReadError::Empty {
                path: path.to_path_buf(),
            });
        }
        let header: Vec<String> = first.split(',').map(|s| s.trim().to_string()).collect();
        for (i, name) in header.iter().enumerate() {
            if header[..i].contains(name) {
                return Err(TraceReadError::DuplicateColumn {
                    path: path.to_path_buf(),
                    column: name.clone(),
                });
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            header,
            lines,
            line: 1,
        })
    }

    /// The trace file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Header names, in file order.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// Index of the column named `name` (the full header name with its unit, e.g.
    /// `z_rate[m/s]`), if the header has it.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Index of the column named `name`, or [`TraceReadError::MissingColumn`].
    pub fn column(&self, name: &str) -> Result<usize, TraceReadError> {
        self.find(name)
            .ok_or_else(|| TraceReadError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }

    /// Indices of all of `names`, in that order; the first missing one is the error.
    pub fn columns<const N: usize>(&self, names: [&str; N]) -> Result<[usize; N], TraceReadError> {
        let mut out = [0; N];
        for (o, n) in out.iter_mut().zip(names) {
            *o = self.column(n)?;
        }
        Ok(out)
    }

    /// Read the next row into `row` (cleared first; one value per header column). Returns the
    /// row's 1-based line number, or `None` at the end of the file. Blank lines are skipped.
    pub fn next_row(&mut self, row: &mut Vec<f64>) -> Result<Option<u64>, TraceReadError> {
        loop {
            let text = match self.lines.next() {
                None => return Ok(None),
                Some(r) => r.map_err(|source| TraceReadError::Io {
                    path: self.path.clone(),
                    source,
                })?,
            };
            self.line += 1;
            let text = text.trim_end_matches('\r');
            if text.trim().is_empty() {
                continue;
            }
            row.clear();
            for (i, field) in text.split(',').enumerate() {
                if i >= self.header.len() {
                    return Err(self.field_count(text));
                }
                let f = field.trim();
                match f.parse::<f64>() {
                    Ok(v) => row.push(v),
                    Err(_) => {
                        return Err(TraceReadError::Number {
                            path: self.path.clone(),
                            line: self.line,
                            index: i + 1,
                            column: self.header[i].clone(),
                            text: f.to_string(),
                        })
                    }
                }
            }
            if row.len() != self.header.len() {
                return Err(self.field_count(text));
            }
            return Ok(Some(self.line));
        }
    }

    fn field_count(&self, text: &str) -> TraceReadError {
        TraceReadError::FieldCount {
            path: self.path.clone(),
            line: self.line,
            expected: self.header.len(),
            found: text.split(',').count(),
        }
    }

    /// Read the remaining rows and keep the columns `names` (in that order), each as a vector
    /// over the rows. A trace without data rows is [`TraceReadError::NoRows`].
    pub fn read_columns(mut self, names: &[&str]) -> Result<Vec<Vec<f64>>, TraceReadError> {
        let idx = names
            .iter()
            .map(|n| self.column(n))
            .collect::<Result<Vec<_>, _>>()?;
        let mut out = vec![Vec::new(); names.len()];
        let mut row = Vec::with_capacity(self.header.len());
        let mut rows = 0u64;
        while self.next_row(&mut row)?.is_some() {
            for (o, &i) in out.iter_mut().zip(&idx) {
                o.push(row[i]);
            }
            rows += 1;
        }
        if rows == 0 {
            return Err(TraceReadError::NoRows { path: self.path });
        }
        Ok(out)
    }
}
