//! Owns the schema of the configuration: every key's documentation, unit and allowed values, declared by each
//! section's file next to its fields, and the checks that read it. The same declaration serves the validation
//! (`check`: the bounds; `check_shape`: a table is a table), the annotated listing and the reference in
//! `docs/configuration.md` (`render.rs`), so that a bound or a unit is written once. A section declares a table's
//! struct and its schema together with `section!` (each field with its doc comment, serde attributes and kind),
//! so that a key's name is written once, and reads every field through [`Field`] (arrays at exactly their length).
//! The key constructors ([`number`], [`table`], ...) build the schema of a table that is not a `section!` (the
//! per-joint tables, `[lqi]`).

use crate::error::{Result, SimError};

/// One key of a table.
#[derive(Debug, Clone, Copy)]
pub struct Key {
    pub name: &'static str,
    pub doc: &'static str,
    pub kind: Kind,
}

/// What a key holds.
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    /// A table with its own keys.
    Table(&'static [Key]),
    /// A number, or an array (of arrays) of numbers each of which is within `bound`.
    Number { unit: &'static str, bound: Bound },
    /// A string; `allowed` lists the accepted values (empty: any string).
    Text(&'static [&'static str]),
    /// `true` or `false`.
    Flag,
}

/// The values a number may take. Every number must be finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// Any finite number (data carried for the reader, such as the paper's printed gains).
    Finite,
    /// In `[lo, hi]`.
    Range(f64, f64),
    /// Strictly positive and in `[lo, hi]` (`lo > 0`).
    Positive(f64, f64),
    /// A pair `[min, max]` with `min < max`, both in `[lo, hi]`.
    Interval(f64, f64),
}

/// Declares a table's struct and its schema from one list of fields, so that a key's name is written once and
/// cannot lack its entry: each field carries its documentation (`///`, which is also the key's text in the schema),
/// its serde attributes, and after `=` its kind, written as in [`kind`]. `Struct::KEYS` is the schema of the
/// table, in the order of the fields (the order of the TOML output and of the reference), and `Struct::key(name)`
/// the schema of a top-level table of it, whose documentation is the struct's doc comment. Every field is read by [`Field::read`], so that an
/// array has exactly its length, and an `Option` field that is `None` is left out of the TOML. What makes a key
/// optional is `#[serde(default)]`: on the field, or on the struct (after its `#[derive(Default)]`) when every key
/// of the table is.
macro_rules! section {
    (
        $(#[doc = $sdoc:literal])*
        $(#[derive($($derive:path),*)])?
        $(#[allow($($allow:ident),*)])?
        $(#[serde($($sserde:tt)*)])?
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])+
                $(#[serde($($serde:tt)*)])*
                pub $field:ident: $ty:ty = $kind:ident($($arg:expr),* $(,)?),
            )*
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, PartialEq, ::serde::Serialize, ::serde::Deserialize $($(, $derive)*)?)]
        $(#[allow($($allow),*)])?
        $(#[serde($($sserde)*)])?
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $(
                $(#[doc = $doc])+
                $(#[serde($($serde)*)])*
                #[serde(
                    deserialize_with = "crate::config::schema::Field::read",
                    skip_serializing_if = "crate::config::schema::Field::absent"
                )]
                pub $field: $ty,
            )*
        }

        impl $name {
            /// The schema of a top-level table `name` of this kind, documented by the struct's doc comment.
            pub const fn key(name: &'static str) -> $crate::config::schema::Key {
                $crate::config::schema::table(
                    name,
                    $crate::config::schema::doc(concat!($($sdoc,)* "")),
                    Self::KEYS,
                )
            }
            /// The schema of this table's keys, in the order of the fields.
            pub const KEYS: &'static [$crate::config::schema::Key] = &[$(
                $crate::config::schema::Key {
                    name: stringify!($field),
                    doc: $crate::config::schema::doc(concat!($($doc),+)),
                    kind: $crate::config::schema::kind::$kind($($arg),*),
                },
            )*];
        }

        impl $crate::config::schema::Field for $name {}
    };
}
pub(crate) use section;

/// How a field of a `section!` is read from TOML and whether it is written back. By default as serde reads the
/// type and always written; fixed-length arrays refuse a wrong length (through toml, serde's arrays would drop
/// extra elements), and an absent `Option` is left out.
pub trait Field: for<'de> serde::Deserialize<'de> {
    fn read<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        Self::deserialize(d)
    }

    /// The field is left out of the serialised TOML.
    fn absent(&self) -> bool {
        false
    }
}

impl Field for f64 {}
impl Field for bool {}
impl Field for String {}
impl Field for Vec<String> {}

impl<const N: usize> Field for [f64; N]
where
    [f64; N]: for<'de> serde::Deserialize<'de>,
{
    fn read<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        super::fixed(d)
    }
}

impl<const N: usize, const M: usize> Field for [[f64; N]; M]
where
    [[f64; N]; M]: for<'de> serde::Deserialize<'de>,
{
    fn read<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let rows = <Vec<Vec<f64>> as serde::Deserialize>::deserialize(d)?;
        let length = |n: usize, expected: usize, what: &str| {
            serde::de::Error::invalid_length(n, &format!("an array of {expected} {what}").as_str())
        };
        let rows: Vec<[f64; N]> = rows
            .iter()
            .map(|row| {
                <[f64; N]>::try_from(row.as_slice()).map_err(|_| length(row.len(), N, "numbers"))
            })
            .collect::<std::result::Result<_, D::Error>>()?;
        <[[f64; N]; M]>::try_from(rows.as_slice()).map_err(|_| length(rows.len(), M, "rows"))
    }
}

impl<T: Field> Field for Option<T> {
    /// Read only when the key is present (the field is `#[serde(default)]`): TOML has no null.
    fn read<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        T::read(d).map(Some)
    }

    fn absent(&self) -> bool {
        self.is_none()
    }
}

/// Implements [`Field`] for types serde reads whole (a section's enums).
macro_rules! plain_field {
    ($($ty:ty),* $(,)?) => {
        $(impl $crate::config::schema::Field for $ty {})*
    };
}
pub(crate) use plain_field;

/// The kinds of the fields of a `section!`, by the names of the key constructors below (without name and doc).
pub mod kind {
    use super::{Bound, Key, Kind};

    pub const fn table(keys: &'static [Key]) -> Kind {
        Kind::Table(keys)
    }

    pub const fn number(unit: &'static str, bound: Bound) -> Kind {
        Kind::Number { unit, bound }
    }

    pub const fn text(allowed: &'static [&'static str]) -> Kind {
        Kind::Text(allowed)
    }

    pub const fn flag() -> Kind {
        Kind::Flag
    }
}

/// A field's documentation as its doc comment's lines joined, without the space that follows each `///`.
pub const fn doc(lines: &'static str) -> &'static str {
    lines.trim_ascii()
}

pub const fn table(name: &'static str, doc: &'static str, keys: &'static [Key]) -> Key {
    Key {
        name,
        doc,
        kind: Kind::Table(keys),
    }
}

pub const fn number(
    name: &'static str,
    unit: &'static str,
    bound: Bound,
    doc: &'static str,
) -> Key {
    Key {
        name,
        doc,
        kind: Kind::Number { unit, bound },
    }
}

pub const fn text(name: &'static str, allowed: &'static [&'static str], doc: &'static str) -> Key {
    Key {
        name,
        doc,
        kind: Kind::Text(allowed),
    }
}

pub const fn flag(name: &'static str, doc: &'static str) -> Key {
    Key {
        name,
        doc,
        kind: Kind::Flag,
    }
}

/// `prefix.name`, or `name` at the top level.
pub fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

/// The TOML type of a value, for messages.
pub fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a float",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// `key` holds a value of the wrong TOML type: it must be `expected` ("a table").
pub fn wrong_type(key: impl Into<String>, expected: &str, got: &toml::Value) -> SimError {
    SimError::config(key, format!("must be {expected}, got {}", type_name(got)))
}

/// Every key the schema declares as a table is a table in `doc`. Serde would read an array in its place by
/// position and drop extra elements, so this runs on the raw document before it is deserialised. Keys the
/// schema does not know are left to serde, whose message lists the known ones.
pub fn check_shape(prefix: &str, keys: &[Key], doc: &toml::Table) -> Result<()> {
    for key in keys {
        let (Kind::Table(sub), Some(value)) = (key.kind, doc.get(key.name)) else {
            continue;
        };
        let name = join(prefix, key.name);
        match value {
            toml::Value::Table(t) => check_shape(&name, sub, t)?,
            other => return Err(wrong_type(name, "a table", other)),
        }
    }
    Ok(())
}

/// Every value of a deserialised configuration (serialised back into `doc`) against its bound. A key of `doc`
/// the schema does not declare is an error too: every field must carry its documentation and range.
pub fn check(prefix: &str, keys: &[Key], doc: &toml::Table) -> Result<()> {
    for (name, value) in doc {
        let full = join(prefix, name);
        let Some(key) = keys.iter().find(|k| k.name == name) else {
            return Err(SimError::config(full, "has no entry in the schema"));
        };
        match (key.kind, value) {
            (Kind::Table(sub), toml::Value::Table(t)) => check(&full, sub, t)?,
            (Kind::Number { bound, .. }, v) => check_number(&full, v, bound)?,
            (Kind::Text(allowed), toml::Value::String(s)) => check_text(&full, s, allowed)?,
            (Kind::Text(allowed), toml::Value::Array(items)) => {
                for (i, item) in items.iter().enumerate() {
                    let key = format!("{full}[{i}]");
                    match item {
                        toml::Value::String(s) => check_text(&key, s, allowed)?,
                        other => return Err(wrong_type(key, "a string", other)),
                    }
                }
            }
            (Kind::Flag, toml::Value::Boolean(_)) => {}
            (_, v) => {
                return Err(SimError::config(
                    full,
                    format!("the schema does not allow {}", type_name(v)),
                ))
            }
        }
    }
    Ok(())
}

fn check_text(key: &str, s: &str, allowed: &[&str]) -> Result<()> {
    if !allowed.is_empty() && !allowed.contains(&s) {
        return Err(SimError::config(
            key,
            format!("unknown value `{s}`; allowed: {}", allowed.join(", ")),
        ));
    }
    Ok(())
}

fn check_number(key: &str, v: &toml::Value, bound: Bound) -> Result<()> {
    match (v, bound) {
        (toml::Value::Array(items), Bound::Interval(lo, hi)) => {
            let [a, b] = items.as_slice() else {
                return Err(SimError::config(key, "must be [min, max]"));
            };
            let (a, b) = (
                float(&format!("{key}[0]"), a)?,
                float(&format!("{key}[1]"), b)?,
            );
            range(&format!("{key}[0]"), a, lo, hi)?;
            range(&format!("{key}[1]"), b, lo, hi)?;
            if a >= b {
                return Err(SimError::config(
                    key,
                    format!("must be [min, max] with min < max, got [{a}, {b}]"),
                ));
            }
            Ok(())
        }
        (toml::Value::Array(items), _) => {
            for (i, item) in items.iter().enumerate() {
                check_number(&format!("{key}[{i}]"), item, bound)?;
            }
            Ok(())
        }
        (v, bound) => bound.check(key, float(key, v)?),
    }
}

fn float(key: &str, v: &toml::Value) -> Result<f64> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(wrong_type(key, "a number", other)),
    }
}

impl Bound {
    /// A scalar against this bound; the error names the key, the allowed range and the value.
    pub fn check(self, key: &str, v: f64) -> Result<()> {
        match self {
            Bound::Finite if v.is_finite() => Ok(()),
            Bound::Finite => Err(SimError::config(
                key,
                format!("must be a finite number, got {v}"),
            )),
            Bound::Range(lo, hi) | Bound::Interval(lo, hi) => range(key, v, lo, hi),
            Bound::Positive(lo, hi) => {
                if !v.is_finite() || v <= 0.0 || v < lo || v > hi {
                    return Err(SimError::config(
                        key,
                        format!("must be a positive finite number in [{lo:e}, {hi:e}], got {v}"),
                    ));
                }
                Ok(())
            }
        }
    }
}

fn range(key: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(SimError::config(
            key,
            format!("must be a finite number in [{lo:e}, {hi:e}], got {v}"),
        ));
    }
    Ok(())
}
