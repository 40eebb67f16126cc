//! Typed access to the fields of a parsed TOML or JSON document, with errors that name the file,
//! the field and the value.

use super::error::ScanError;
use super::limits::MAX_BOX_SIDE_M;
use crate::catalog::BoxDims;
use serde_json::Value;
use std::path::Path;

/// A parsed document (TOML is converted to the JSON data model) and the file it came from.
#[derive(Debug, Clone, Copy)]
pub struct Doc<'a> {
    path: &'a Path,
    value: &'a Value,
    prefix: &'a str,
}

/// Parses TOML text into the JSON data model.
/// Non-finite TOML floats (`nan`, `inf`) become strings, so that the field reader reports them
/// by name instead of losing them.
pub fn parse_toml(path: &Path, text: &str) -> Result<Value, ScanError> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| ScanError::syntax(path, format!("invalid TOML: {e}")))?;
    Ok(toml_to_json(toml::Value::Table(table)))
}

/// A number as TOML text that reads back as the same `f64` (`2.0`, `0.025`; `1e300` in full,
/// not as an integer TOML could not hold).
pub fn toml_float(x: f64) -> String {
    toml::Value::Float(x).to_string()
}

/// A string as a TOML string, with TOML's escapes (control characters included).
pub fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

/// Three numbers as a TOML array, each as [`toml_float`] writes it.
pub fn toml_floats(xs: [f64; 3]) -> String {
    format!(
        "[{}, {}, {}]",
        toml_float(xs[0]),
        toml_float(xs[1]),
        toml_float(xs[2])
    )
}

fn toml_to_json(v: toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::String(s),
        toml::Value::Integer(i) => Value::from(i),
        toml::Value::Float(f) => serde_json::Number::from_f64(f)
            .map_or_else(|| Value::String(f.to_string()), Value::Number),
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(a.into_iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => {
            Value::Object(t.into_iter().map(|(k, v)| (k, toml_to_json(v))).collect())
        }
    }
}

/// Parses JSON text. The non-standard tokens `NaN`, `Infinity` and `-Infinity` (which Python's
/// `json` module writes) are read as strings, so that the field reader names them.
pub fn parse_json(path: &Path, text: &str) -> Result<Value, ScanError> {
    match serde_json::from_str(text) {
        Ok(v) => Ok(v),
        Err(first) => serde_json::from_str(&quote_non_finite(text))
            .map_err(|_| ScanError::syntax(path, format!("invalid JSON: {first}"))),
    }
}

/// Puts quotes around bare `NaN`, `Infinity` and `-Infinity` tokens outside strings.
fn quote_non_finite(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 16);
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        if let Some(token) = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t))
        {
            out.push('"');
            out.push_str(token);
            out.push('"');
            rest = &rest[token.len()..];
            continue;
        }
        if c == '"' {
            in_string = true;
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

/// Shows a value briefly for an error message.
fn show(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 80 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(77).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s
    }
}

impl<'a> Doc<'a> {
    /// The document at the top level.
    pub fn new(path: &'a Path, value: &'a Value) -> Self {
        Self {
            path,
            value,
            prefix: "",
        }
    }

    /// The file.
    pub fn path(&self) -> &'a Path {
        self.path
    }

    /// The underlying value.
    pub fn value(&self) -> &'a Value {
        self.value
    }

    /// The full dotted name of a field of this document.
    pub fn name(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    /// An error about field `key` of this document.
    pub fn err(&self, key: &str, value: impl ToString, reason: impl Into<String>) -> ScanError {
        ScanError::field(self.path, self.name(key), value, reason)
    }

    /// A field, or `None` when absent (or JSON null).
    pub fn get(&self, key: &str) -> Option<&'a Value> {
        self.value.get(key).filter(|v| !v.is_null())
    }

    /// A field that must be present.
    pub fn require(&self, key: &str) -> Result<&'a Value, ScanError> {
        self.get(key)
            .ok_or_else(|| self.err(key, "<missing>", "required field is absent"))
    }

    /// A sub-table; `None` when absent. `name` must live as long as the document (a literal).
    pub fn table(&self, key: &'a str) -> Result<Option<Doc<'a>>, ScanError> {
        match self.get(key) {
            None => Ok(None),
            Some(v) if v.is_object() => Ok(Some(Doc {
                path: self.path,
                value: v,
                prefix: key,
            })),
            Some(v) => Err(self.err(key, show(v), "expected a table")),
        }
    }

    /// A finite number.
    pub fn f64(&self, key: &str) -> Result<f64, ScanError> {
        let v = self.require(key)?;
        as_finite(v).ok_or_else(|| self.err(key, show(v), "expected a finite number"))
    }

    /// A finite number, or `default` when absent.
    pub fn f64_or(&self, key: &str, default: f64) -> Result<f64, ScanError> {
        if self.get(key).is_some() {
            self.f64(key)
        } else {
            Ok(default)
        }
    }

    /// A positive finite number, or `default` when absent.
    pub fn positive_or(&self, key: &str, default: f64) -> Result<f64, ScanError> {
        let x = self.f64_or(key, default)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(key, x, "must be positive"))
        }
    }

    /// A non-negative integer.
    pub fn usize(&self, key: &str) -> Result<usize, ScanError> {
        let v = self.require(key)?;
        v.as_u64()
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| self.err(key, show(v), "expected a non-negative integer"))
    }

    /// A string.
    pub fn str(&self, key: &str) -> Result<&'a str, ScanError> {
        let v = self.require(key)?;
        v.as_str()
            .ok_or_else(|| self.err(key, show(v), "expected a string"))
    }

    /// A string, or `None` when absent.
    pub fn str_opt(&self, key: &str) -> Result<Option<&'a str>, ScanError> {
        if self.get(key).is_some() {
            self.str(key).map(Some)
        } else {
            Ok(None)
        }
    }

    /// An array of exactly `N` finite numbers.
    pub fn array<const N: usize>(&self, key: &str) -> Result<[f64; N], ScanError> {
        let v = self.require(key)?;
        numbers::<N>(v).map_err(|(i, bad)| match (i, bad) {
            (Some(i), Some(bad)) => ScanError::field(
                self.path,
                format!("{}[{i}]", self.name(key)),
                show(bad),
                "expected a finite number",
            ),
            _ => self.err(key, show(v), format!("expected an array of {N} numbers")),
        })
    }
}

impl Doc<'_> {
    /// A box's three sides in metres (`dims_m = [a, b, c]`), each positive and at most
    /// [`MAX_BOX_SIDE_M`].
    pub fn box_dims(&self, key: &str) -> Result<BoxDims, ScanError> {
        let sides = self.array::<3>(key)?;
        if let Some((i, &side)) = sides.iter().enumerate().find(|(_, s)| **s > MAX_BOX_SIDE_M) {
            return Err(ScanError::field(
                self.path,
                format!("{}[{i}]", self.name(key)),
                format!("{side:?}"),
                format!("a box side may be at most {MAX_BOX_SIDE_M} m"),
            ));
        }
        BoxDims::new(sides)
            .ok_or_else(|| self.err(key, format!("{sides:?}"), "every side must be positive"))
    }
}

/// A JSON number as a finite `f64`.
pub fn as_finite(v: &Value) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite())
}

/// `Err((Some(i), Some(elem)))` names a bad element; `Err((None, None))` a wrong shape.
fn numbers<const N: usize>(v: &Value) -> Result<[f64; N], (Option<usize>, Option<&Value>)> {
    let arr = v.as_array().filter(|a| a.len() == N).ok_or((None, None))?;
    let mut out = [0.0; N];
    for (i, e) in arr.iter().enumerate() {
        out[i] = as_finite(e).ok_or((Some(i), Some(e)))?;
    }
    Ok(out)
}
