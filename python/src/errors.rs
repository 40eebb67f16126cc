//! The library's errors as Python exceptions: `FusebotError`, a `ValueError`, whose message is
//! the error's `Display` text (the one `fusebot` prints after `fusebot: error:`), with every
//! cause in the chain joined by `: ` as the command does.

use pyo3::PyErr;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;

create_exception!(
    fusebot,
    FusebotError,
    PyValueError,
    "Bad input to fusebot: a scan file, a field or a value. The message names the file, the \
     field and the value, as the `fusebot` command's."
);

/// `e` and its causes, as the command prints them (`anyhow`'s `{:#}`).
pub fn message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// A library error as a `FusebotError`.
pub fn fusebot_error(e: impl std::error::Error + 'static) -> PyErr {
    FusebotError::new_err(message(&e))
}

/// A message as a `FusebotError`.
pub fn bad(text: impl Into<String>) -> PyErr {
    FusebotError::new_err(text.into())
}
