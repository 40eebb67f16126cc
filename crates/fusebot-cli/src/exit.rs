//! Exit codes: 2 when the input (or an output path) is at fault, 1 otherwise. Every error of
//! reading a bag ([`BagError`]) is about the bag, its template or an output: 2.

use fusebot_core::io::bag::BagError;
use fusebot_core::io::{OutputError, ScanError};

/// Bad input that is not a file-format problem (an argument naming a missing frame, say).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// 2 if any error in the chain is about the input or an output that cannot be written, else 1.
pub fn code_for(err: &anyhow::Error) -> i32 {
    let bad_input = err.chain().any(|e| {
        e.is::<ScanError>() || e.is::<BadInput>() || e.is::<OutputError>() || e.is::<BagError>()
    });
    if bad_input { 2 } else { 1 }
}
