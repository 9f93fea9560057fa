//! Plant configuration from TOML: the user's file is laid over the built-in defaults, so a file
//! need only name what it changes. Unknown keys, wrong types and out-of-range values are refused
//! with the name of the field.

use crate::model::validate;
use crate::model::{ParamError, PlantParams};
use std::path::{Path, PathBuf};

/// Why a configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// OS error.
        source: std::io::Error,
    },
    /// Not TOML, or a key or type the plant does not know.
    #[error("config file {path}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's message, naming the key.
        message: String,
    },
    /// Parsed, but a value is out of range.
    #[error("config file {path}: {source}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Which field and why.
        source: ParamError,
    },
}

fn merge(base: &mut toml::Value, over: toml::Value) {
    match (base, over) {
        (toml::Value::Table(b), toml::Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// Parameters from TOML text laid over the defaults (`origin` names the source in messages).
pub fn params_from_toml(text: &str, origin: &Path) -> Result<PlantParams, ConfigError> {
    let parse = |message: String| ConfigError::Parse {
        path: origin.to_path_buf(),
        message,
    };
    let over: toml::Value = toml::from_str(text).map_err(|e| parse(e.message().to_string()))?;
    let mut base = toml::Value::try_from(PlantParams::default())
        .map_err(|e| parse(format!("internal: defaults do not serialise: {e}")))?;
    merge(&mut base, over);
    let params: PlantParams = base
        .try_into()
        .map_err(|e: toml::de::Error| parse(e.to_string().trim().replace('\n', " ")))?;
    validate(&params).map_err(|source| ConfigError::Invalid {
        path: origin.to_path_buf(),
        source,
    })?;
    Ok(params)
}

/// Parameters from a TOML file, or the defaults when `path` is `None`.
pub fn load(path: Option<&Path>) -> Result<PlantParams, ConfigError> {
    match path {
        None => Ok(PlantParams::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Read {
                path: p.to_path_buf(),
                source,
            })?;
            params_from_toml(&text, p)
        }
    }
}

/// The effective parameters as TOML, for `crane-plant params`.
pub fn to_toml(p: &PlantParams) -> String {
    toml::to_string_pretty(p).unwrap_or_else(|e| format!("# cannot serialise parameters: {e}\n"))
}
