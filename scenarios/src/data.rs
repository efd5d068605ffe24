//! Where the shipped scenarios are.

/// `$HEXSKIN_DATA` when set (a folder holding `configs/`, e.g. a copy of `scenarios/` for an
/// installed binary), else this crate's folder in the source tree it was built from — so
/// `cargo install --path scenarios` finds them from any folder while that tree stays.
pub fn data_dir() -> std::path::PathBuf {
    match std::env::var_os("HEXSKIN_DATA") {
        Some(d) if !d.is_empty() => std::path::PathBuf::from(d),
        _ => std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
    }
}
