//! `hexskin buttons`: bad input (issue 5). The scripted teach-and-press scenario is not shipped
//! yet (see docs/GRASP.md).

use std::process::Command;

#[test]
fn buttons_file_without_buttons_section_is_an_error() {
    let dir = std::env::temp_dir().join(format!("hexskin-buttons-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("b.toml");
    std::fs::write(&p, "[robot]\nbuiltin = \"hrp2-upper\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin"))
        .args(["buttons", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("no [buttons] section"), "{err}");
}

#[test]
fn buttons_unknown_field_names_line_and_field() {
    let dir = std::env::temp_dir().join(format!("hexskin-buttons2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("b.toml");
    std::fs::write(
        &p,
        "[robot]\nbuiltin = \"hrp2-upper\"\n[buttons]\nbuttons = []\nbogus = 1\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hexskin"))
        .args(["buttons", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("b.toml:5") && err.contains("bogus"), "{err}");
}
