//! One error type for the CLI: a one-line message and an exit code (2 = bad input, 1 = failure).

use std::fmt;

/// A user-facing error: printed as one line on stderr, then the process exits with `code`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CliError {
    pub msg: String,
    pub code: i32,
}

impl CliError {
    /// Bad input (a file, a flag, a field): exit code 2.
    pub fn input(msg: impl Into<String>) -> Self {
        Self {
            msg: one_line(msg.into()),
            code: 2,
        }
    }
    /// Something went wrong while running valid input: exit code 1.
    pub fn runtime(msg: impl Into<String>) -> Self {
        Self {
            msg: one_line(msg.into()),
            code: 1,
        }
    }
}

fn one_line(s: String) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.msg)
    }
}

impl std::error::Error for CliError {}
