//! Owns the way a document becomes a `Config`: parsing (errors on one line, with line and column), the `base`
//! a document may name (a preset, or a file relative to the document) with the document's keys merged into it,
//! `KEY=VALUE` assignments, and the final shape check, deserialisation and validation.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::schema::{check_shape, join, type_name, wrong_type};
use super::{preset_text, Config, PRESET_NAMES, SCHEMA};
use crate::error::{Result, SimError};

/// Bases may name bases; a chain longer than this is a mistake (and a cycle is reported as one).
const MAX_BASES: usize = 16;

/// A file's text, or an I/O error naming the path.
pub(super) fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| SimError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// A document (read from `path`, if any), its base resolved, `sets` applied, validated.
pub(super) fn document(text: &str, path: Option<&Path>, sets: &[Set]) -> Result<Config> {
    let doc = parse(text, None)?;
    if !doc.contains_key("base") && sets.is_empty() {
        // A document on its own deserialises from its text, so that a wrong type is reported with its line.
        check_shape("", SCHEMA, &doc)?;
        let cfg: Config = toml::from_str(text).map_err(|e| SimError::Toml(one_line(text, &e)))?;
        cfg.validate()?;
        return Ok(cfg);
    }
    let mut chain = path.map(|p| vec![identity(p)]).unwrap_or_default();
    let mut doc = with_base(doc, path.and_then(Path::parent), &mut chain)?;
    for set in sets {
        set.apply(&mut doc)?;
    }
    from_table(doc)
}

/// A merged document: shape, deserialisation (errors name the dotted key) and validation.
pub(super) fn from_table(doc: toml::Table) -> Result<Config> {
    check_shape("", SCHEMA, &doc)?;
    let cfg: Config = serde_path_to_error::deserialize(toml::Value::Table(doc)).map_err(|e| {
        let key = match e.path().to_string() {
            root if root == "." => "(top level)".to_string(),
            key => key,
        };
        SimError::config(key, e.inner().message().trim().replace('\n', " "))
    })?;
    cfg.validate()?;
    Ok(cfg)
}

fn parse(text: &str, path: Option<&Path>) -> Result<toml::Table> {
    toml::from_str(text).map_err(|e| {
        let message = one_line(text, &e);
        SimError::Toml(match path {
            Some(p) => format!("{}: {message}", p.display()),
            None => message,
        })
    })
}

/// How a file is recognised in a chain of bases.
fn identity(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
}

/// `doc` merged into the base it names (recursively), or `doc` itself. `dir` is where a relative base is
/// looked for; `chain` the files already on the way.
fn with_base(
    mut doc: toml::Table,
    dir: Option<&Path>,
    chain: &mut Vec<PathBuf>,
) -> Result<toml::Table> {
    let Some(base) = doc.remove("base") else {
        return Ok(doc);
    };
    let toml::Value::String(name) = base else {
        return Err(SimError::config(
            "base",
            format!(
                "must be a preset name ({}) or a path to a TOML file, got {}",
                PRESET_NAMES.join(", "),
                type_name(&base)
            ),
        ));
    };
    let mut merged = if PRESET_NAMES.contains(&name.as_str()) {
        with_base(parse(preset_text(&name)?, None)?, None, chain)?
    } else {
        let path = match dir {
            Some(dir) => dir.join(&name),
            None => PathBuf::from(&name),
        };
        let id = identity(&path);
        if chain.contains(&id) {
            return Err(SimError::config(
                "base",
                format!(
                    "`{}` is its own base (through {} files)",
                    path.display(),
                    chain.len()
                ),
            ));
        }
        if chain.len() >= MAX_BASES {
            return Err(SimError::config(
                "base",
                format!(
                    "more than {MAX_BASES} bases in a chain, at `{}`",
                    path.display()
                ),
            ));
        }
        chain.push(id);
        let text = read(&path)?;
        with_base(parse(&text, Some(&path))?, path.parent(), chain)?
    };
    merge(&mut merged, doc, "")?;
    Ok(merged)
}

/// Merge `overlay` into `base`: tables key by key, anything else replaced. A table of `base` stays a table.
pub(super) fn merge(base: &mut toml::Table, overlay: toml::Table, prefix: &str) -> Result<()> {
    for (name, value) in overlay {
        let key = join(prefix, &name);
        if let Some(toml::Value::Table(existing)) = base.get_mut(&name) {
            let toml::Value::Table(sub) = value else {
                return Err(wrong_type(key, "a table", &value));
            };
            merge(existing, sub, &key)?;
        } else {
            base.insert(name, value);
        }
    }
    Ok(())
}

/// One assignment `KEY=VALUE`: a dotted key (`links.boom.mass`; an array element as `noise.process_psd[1]`) and
/// a TOML value (`600`, `[1, 2]`, `true`, `"fee"`). A value that is not TOML, such as `fee` unquoted, is taken
/// as a string, so that strings need quotes only when they would read as another type (`"600"`).
#[derive(Debug, Clone, PartialEq)]
pub struct Set {
    pub key: String,
    pub value: toml::Value,
}

impl FromStr for Set {
    type Err = SimError;

    fn from_str(assignment: &str) -> Result<Set> {
        let Some((key, value)) = assignment.split_once('=') else {
            return Err(SimError::config(
                assignment.trim(),
                "an assignment must read KEY=VALUE, such as links.boom.mass=600",
            ));
        };
        let key = key.trim().to_string();
        if key.is_empty() || key.split('.').any(|part| path_part(part).is_none()) {
            return Err(SimError::config(
                key,
                "not a dotted key (names of letters, digits and _ separated by dots, an array element as name[i])",
            ));
        }
        let value = value.trim();
        let value =
            toml::Value::from_str(value).unwrap_or_else(|_| toml::Value::String(value.to_string()));
        Ok(Set { key, value })
    }
}

/// `name` or `name[i][j]...`: the name and the indices.
fn path_part(part: &str) -> Option<(&str, Vec<usize>)> {
    let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
    let valid = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    if name.is_empty() || !name.chars().all(valid) {
        return None;
    }
    let mut indices = Vec::new();
    while !rest.is_empty() {
        let close = rest.find(']')?;
        indices.push(rest.strip_prefix('[')?[..close - 1].parse().ok()?);
        rest = &rest[close + 1..];
    }
    Some((name, indices))
}

impl Set {
    /// Assign the value in `doc`, creating the tables on the way.
    pub fn apply(&self, doc: &mut toml::Table) -> Result<()> {
        let parts: Vec<(&str, Vec<usize>)> = self.key.split('.').filter_map(path_part).collect();
        let Some(((last, last_indices), parents)) = parts.split_last() else {
            return Err(SimError::config(&self.key, "empty key"));
        };
        let mut table = doc;
        let mut at = String::new();
        for (name, indices) in parents {
            at = join(&at, name);
            if !indices.is_empty() {
                return Err(SimError::config(
                    at,
                    "an index may only follow the last name of the key",
                ));
            }
            let entry = table
                .entry(name.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            table = match entry {
                toml::Value::Table(t) => t,
                other => {
                    return Err(SimError::config(
                        at,
                        format!(
                            "is {}, not a table, so it has no key `{}`",
                            type_name(other),
                            self.key
                        ),
                    ))
                }
            };
        }
        if last_indices.is_empty() {
            table.insert(last.to_string(), self.value.clone());
            return Ok(());
        }
        let mut at = join(&at, last);
        let mut slot = table
            .get_mut(*last)
            .ok_or_else(|| SimError::config(&at, "is not set, so it has no elements to assign"))?;
        for &i in last_indices {
            let toml::Value::Array(items) = slot else {
                return Err(SimError::config(
                    at,
                    format!("is {}, not an array", type_name(slot)),
                ));
            };
            let len = items.len();
            slot = items.get_mut(i).ok_or_else(|| {
                SimError::config(
                    &at,
                    format!("has {len} elements; index {i} is out of range"),
                )
            })?;
            at = format!("{at}[{i}]");
        }
        *slot = self.value.clone();
        Ok(())
    }
}

/// A TOML error on one line: "line L, column C: message" (toml's own rendering spans several lines).
pub(super) fn one_line(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let line_start = before.rfind('\n').map_or(0, |i| i + 1);
            let column = before.len() - line_start + 1;
            let source = text[line_start..].lines().next().unwrap_or("").trim();
            format!("line {line}, column {column}: {message} (in `{source}`)")
        }
        None => message,
    }
}
