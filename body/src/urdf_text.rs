//! What exported URDF files commonly get wrong that does not matter here, made right before the
//! parser sees it, each reported once: an empty `<texture/>` in a material (the parser wants a
//! `filename`), a `<material>` inside a `<geometry>` (a material belongs to the visual), and an
//! unexpanded xacro `$(optenv NAME DEFAULT)`, taken at its default (never at the environment's
//! value, so a file reads the same everywhere), and a number with a stray second dot after its
//! decimals (`-1.57.`), read without it. Unknown tags (`<gazebo>`, `<transmission>`, …) the
//! parser already skips; missing inertials are taken as massless. Where it matters the import stays
//! strict (a kinematic loop, a missing parent, a joint kind it cannot simulate: `urdf.rs`), and a
//! number the parser refuses is named with its line ([`first_bad_number`]).

/// `text` made right as the module says, and one warning per kind of leniency applied (empty
/// when the file needed none).
pub fn lenient(text: &str) -> (String, Vec<String>) {
    let (text, textures) = without_empty_textures(text);
    let (text, materials) = without_materials_in_geometry(&text);
    let (text, optenv) = optenv_defaults(&text);
    let (text, dots) = without_trailing_dots(&text);
    let mut warnings = Vec::new();
    if textures > 0 {
        warnings.push(format!(
            "URDF: {textures} <texture> element(s) without a filename ignored"
        ));
    }
    if materials > 0 {
        warnings.push(format!(
            "URDF: {materials} <material> element(s) inside a <geometry> ignored"
        ));
    }
    if optenv > 0 {
        warnings.push(format!(
            "URDF: {optenv} xacro $(optenv NAME DEFAULT) substitution(s) taken at their defaults"
        ));
    }
    if let Some(first) = dots.first() {
        warnings.push(format!(
            "URDF: {} number(s) ending in a second '.' read without it (first: {first})",
            dots.len()
        ));
    }
    (text, warnings)
}

/// A number of a numeric attribute written with a stray trailing dot after its decimals
/// (`lower="-1.57."`) read without the dot; the changed places, as `line L: NAME="…"`.
fn without_trailing_dots(text: &str) -> (String, Vec<String>) {
    let fix = |t: &str| -> Option<String> {
        let stripped = t.strip_suffix('.')?;
        (stripped.contains('.') && t.parse::<f64>().is_err() && stripped.parse::<f64>().is_ok())
            .then(|| stripped.to_string())
    };
    let mut changed = Vec::new();
    let mut out = String::with_capacity(text.len());
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let mut copied = 0;
        for (name, range) in attributes(line) {
            let value = &line[range.clone()];
            if !(NUMERIC_ATTRIBUTES.contains(&name)
                && value.split_whitespace().any(|t| fix(t).is_some()))
            {
                continue;
            }
            let fixed: Vec<String> = value
                .split_whitespace()
                .map(|t| fix(t).unwrap_or_else(|| t.to_string()))
                .collect();
            changed.push(format!("line {}: {name}=\"{value}\"", i + 1));
            out.push_str(&line[copied..range.start]);
            out.push_str(&fixed.join(" "));
            copied = range.end;
        }
        out.push_str(&line[copied..]);
    }
    (out, changed)
}

/// `<material …/>` or `<material …>…</material>` elements inside `<geometry>…</geometry>` removed.
fn without_materials_in_geometry(text: &str) -> (String, usize) {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut removed = 0;
    while let Some(g) = rest.find("<geometry") {
        let Some(end) = rest[g..].find("</geometry>").map(|e| g + e) else {
            break;
        };
        out.push_str(&rest[..g]);
        let mut inner = &rest[g..end];
        while let Some(m) = inner.find("<material") {
            let after = &inner[m..];
            let Some(close) = after.find('>') else { break };
            let stop = if after[..close].ends_with('/') {
                close + 1
            } else if let Some(e) = after.find("</material>") {
                e + "</material>".len()
            } else {
                break;
            };
            out.push_str(&inner[..m]);
            inner = &after[stop..];
            removed += 1;
        }
        out.push_str(inner);
        rest = &rest[end..];
    }
    out.push_str(rest);
    (out, removed)
}

/// Every `$(optenv NAME DEFAULT…)` replaced by its DEFAULT (empty when it has none).
fn optenv_defaults(text: &str) -> (String, usize) {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut replaced = 0;
    while let Some(at) = rest.find("$(optenv ") {
        let Some(close) = rest[at..].find(')').map(|c| at + c) else {
            break;
        };
        let inner = &rest[at + "$(optenv ".len()..close];
        let default: Vec<&str> = inner.split_whitespace().skip(1).collect();
        out.push_str(&rest[..at]);
        out.push_str(&default.join(" "));
        rest = &rest[close + 1..];
        replaced += 1;
    }
    out.push_str(rest);
    (out, replaced)
}

/// Attributes whose values are numbers (or lists of numbers) in URDF.
const NUMERIC_ATTRIBUTES: &[&str] = &[
    "xyz",
    "rpy",
    "lower",
    "upper",
    "effort",
    "velocity",
    "value",
    "ixx",
    "ixy",
    "ixz",
    "iyy",
    "iyz",
    "izz",
    "scale",
    "size",
    "radius",
    "length",
    "rgba",
    "damping",
    "friction",
    "multiplier",
    "offset",
];

/// The first numeric attribute whose value is not a number, as `line L: attribute NAME="…" is
/// not a number` (what the parser's own message, without a place, does not say).
pub fn first_bad_number(text: &str) -> Option<String> {
    text.lines().enumerate().find_map(|(i, line)| {
        attributes(line).into_iter().find_map(|(name, range)| {
            let value = &line[range];
            (NUMERIC_ATTRIBUTES.contains(&name)
                && value.split_whitespace().any(|t| t.parse::<f64>().is_err()))
            .then(|| {
                format!(
                    "line {}: attribute {name}=\"{value}\" is not a number",
                    i + 1
                )
            })
        })
    })
}

/// The `NAME="VALUE"` attributes of one line: each name, and where its value lies in the line.
fn attributes(line: &str) -> Vec<(&str, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(eq) = line[at..].find("=\"").map(|e| at + e) {
        let name_start = line[..eq]
            .rfind(|c: char| c.is_whitespace() || c == '<')
            .map_or(0, |p| p + 1);
        let value_start = eq + 2;
        let Some(len) = line[value_start..].find('"') else {
            break;
        };
        out.push((
            &line[name_start.max(at)..eq],
            value_start..value_start + len,
        ));
        at = value_start + len + 1;
    }
    out
}

/// `text` with every `<texture>` element that names no file removed, and how many.
fn without_empty_textures(text: &str) -> (String, usize) {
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
    (out, removed)
}

#[cfg(test)]
mod tests {
    use super::{first_bad_number, lenient};

    #[test]
    fn materials_in_geometry_and_optenv_are_made_right_and_bad_numbers_named() {
        let text = "<visual><geometry><mesh filename=\"a.obj\"/><material name=\"grey\"/></geometry>\n<material name=\"m\"><color rgba=\"1 1 1 1\"/></material></visual>\n<origin xyz=\"$(optenv IMU_XYZ 0.19 0 0.149)\"/>";
        let (fixed, warnings) = lenient(text);
        assert!(!fixed.contains("<material name=\"grey\"/>"), "{fixed}");
        assert!(
            fixed.contains("<material name=\"m\">"),
            "the visual's own material stays: {fixed}"
        );
        assert!(fixed.contains("xyz=\"0.19 0 0.149\""), "{fixed}");
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert_eq!(first_bad_number(&fixed), None);
        let bad = "<robot>\n  <limit effort=\"10.0\" lower=\"-1.5x\" upper=\"1.57\"/>\n</robot>";
        assert_eq!(
            first_bad_number(bad).as_deref(),
            Some("line 2: attribute lower=\"-1.5x\" is not a number")
        );
        // a stray second dot is read without it, once reported with its line
        let dotted = "<robot>\n  <limit effort=\"10.\" lower=\"-1.57.\" upper=\"1.57\"/>\n</robot>";
        let (fixed, warnings) = lenient(dotted);
        assert!(
            fixed.contains("effort=\"10.\" lower=\"-1.57\" upper"),
            "{fixed}"
        );
        assert_eq!(first_bad_number(&fixed), None);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(
            warnings[0].contains("line 2: lower=\"-1.57.\""),
            "{warnings:?}"
        );
        assert_eq!(lenient(&fixed).0, fixed, "nothing more to change");
    }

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
