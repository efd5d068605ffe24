//! What exported URDF files commonly get wrong that does not matter here, made right before the
//! parser sees it, each reported once: an empty `<texture/>` in a material (the parser wants a
//! `filename`). Unknown tags (`<gazebo>`, `<transmission>`, …) the parser already skips; missing
//! inertials are taken as massless. Where it matters the import stays strict (a kinematic loop, a
//! missing parent, a joint kind it cannot simulate: `urdf.rs`).

/// `text` with every `<texture>` element that names no file removed, and one warning per kind of
/// leniency applied (empty when the file needed none).
pub fn lenient(text: &str) -> (String, Vec<String>) {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut removed = 0usize;
    while let Some(at) = rest.find("<texture") {
        let after = &rest[at + "<texture".len()..];
        // `<textures…>` or `<texture_x…>` is another tag
        if !after.starts_with(|c: char| c.is_whitespace() || c == '/' || c == '>') {
            out.push_str(&rest[..at + "<texture".len()]);
            rest = after;
            continue;
        }
        let Some(close) = after.find('>') else { break };
        let tag = &after[..close];
        let end = if tag.ends_with('/') {
            Some(close + 1)
        } else {
            after.find("</texture>").map(|e| e + "</texture>".len())
        };
        match end {
            Some(end) if !tag.contains("filename") => {
                out.push_str(&rest[..at]);
                rest = &after[end..];
                removed += 1;
            }
            _ => {
                out.push_str(&rest[..at + "<texture".len()]);
                rest = after;
            }
        }
    }
    out.push_str(rest);
    let mut warnings = Vec::new();
    if removed > 0 {
        warnings.push(format!(
            "URDF: {removed} <texture> element(s) without a filename ignored"
        ));
    }
    (out, warnings)
}

#[cfg(test)]
mod tests {
    use super::lenient;

    #[test]
    fn empty_textures_go_and_named_ones_stay() {
        let text = r#"<material name="a"><texture/></material>
<material name="b"><texture filename="b.png"/></material>
<material name="c"><texture ></texture></material><textures/>"#;
        let (fixed, warnings) = lenient(text);
        assert!(
            !fixed.contains("<texture/>") && !fixed.contains("<texture >"),
            "{fixed}"
        );
        assert!(fixed.contains(r#"<texture filename="b.png"/>"#), "{fixed}");
        assert!(fixed.contains("<textures/>"), "{fixed}");
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("2 <texture>"), "{warnings:?}");
        let (same, none) = lenient("<robot name=\"r\"/>");
        assert_eq!(same, "<robot name=\"r\"/>");
        assert!(none.is_empty());
    }
}
