//! Reading config files: TOML (and JSON) into typed structs, with errors that name file, line and
//! field on one line.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::CliError;

/// Read a file to a string; a missing or unreadable file is bad input.
pub fn read_text(path: &Path) -> Result<String, CliError> {
    std::fs::read_to_string(path)
        .map_err(|e| CliError::input(format!("{}: cannot read file: {e}", path.display())))
}

/// Parse TOML text into `T`. Errors read `FILE:LINE: MESSAGE` (the message of `toml` names the
/// field, e.g. "unknown field `foo`, expected one of …").
pub fn parse_toml<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, CliError> {
    toml::from_str::<T>(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        let msg = e.message().trim().to_string();
        match line {
            Some(l) => CliError::input(format!("{origin}:{l}: {msg}")),
            None => CliError::input(format!("{origin}: {msg}")),
        }
    })
}

/// Read and parse a TOML file.
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<T, CliError> {
    let text = read_text(path)?;
    parse_toml(&text, &path.display().to_string())
}

/// Parse JSON text into `T`; errors read `FILE:LINE: MESSAGE`.
pub fn parse_json<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, CliError> {
    serde_json::from_str::<T>(text)
        .map_err(|e| CliError::input(format!("{origin}:{}: {e}", e.line())))
}

/// Read and parse a JSON file.
pub fn load_json<T: DeserializeOwned>(path: &Path) -> Result<T, CliError> {
    let text = read_text(path)?;
    parse_json(&text, &path.display().to_string())
}

/// Write `bytes` to `path` atomically: a temporary file beside it, then a rename, so a crash never
/// leaves a half-written file and an existing file is replaced only by a complete one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| CliError::input(format!("{}: not a file path", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        CliError::runtime(format!("{}: cannot write file: {e}", path.display()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Demo {
        a: u32,
        b: Option<String>,
    }

    #[test]
    fn unknown_field_names_line_and_field() {
        let err = parse_toml::<Demo>("a = 1\nzzz = 2\n", "demo.toml").unwrap_err();
        assert_eq!(err.code, 2);
        assert!(err.msg.starts_with("demo.toml:2:"), "{}", err.msg);
        assert!(err.msg.contains("zzz"), "{}", err.msg);
        assert!(!err.msg.contains('\n'));
    }

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = std::env::temp_dir().join(format!("hexskin-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
