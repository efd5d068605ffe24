//! A file's text and its name, for errors found after parsing: `FILE:LINE: field: message`.

use std::path::{Path, PathBuf};

use crate::{CliError, locate};

/// A parsed file's text and origin (its path as the user gave it), borrowed: what an error about
/// one of its fields needs to name the line.
#[derive(Debug, Clone, Copy)]
pub struct Source<'a> {
    pub text: &'a str,
    pub origin: &'a str,
}

impl<'a> Source<'a> {
    pub fn new(text: &'a str, origin: &'a str) -> Self {
        Self { text, origin }
    }

    /// `FILE:LINE: path: msg`, the line where `path` (e.g. `grasp.areas[2].links`) is, when found.
    pub fn field_error(&self, path: &str, msg: &str) -> CliError {
        field_error(self.text, self.origin, path, msg)
    }

    /// The folder that relative paths in the file are relative to.
    pub fn base_dir(&self) -> PathBuf {
        Path::new(self.origin)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }
}

/// `FILE:LINE: path: msg`, the line of `path` found with [`locate::line_of`].
pub fn field_error(text: &str, origin: &str, path: &str, msg: &str) -> CliError {
    match locate::line_of(text, path) {
        Some(line) => CliError::input(format!("{origin}:{line}: {path}: {msg}")),
        None => CliError::input(format!("{origin}: {path}: {msg}")),
    }
}
