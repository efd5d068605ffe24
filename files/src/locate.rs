//! Find the line of a field in TOML text from a path such as `network.patches[1].rows`, so that
//! errors found after parsing (a zero size, an interface on an interior port) still name
//! `FILE:LINE`. Best effort: the deepest part of the path that is found gives the line.

/// 1-based line of `path` in `text`, if any part of it can be found.
pub fn line_of(text: &str, path: &str) -> Option<usize> {
    let segs: Vec<(String, Option<usize>)> = path
        .split('.')
        .map(|s| match s.find('[') {
            Some(i) => (
                s[..i].to_string(),
                s[i + 1..].trim_end_matches(']').parse().ok(),
            ),
            None => (s.to_string(), None),
        })
        .collect();
    let lines: Vec<&str> = text.lines().collect();
    let mut best = None;
    // try the longest prefix of the path that names a table header, then keys inside it
    for depth in (1..=segs.len()).rev() {
        let header: Vec<&str> = segs[..depth].iter().map(|(n, _)| n.as_str()).collect();
        let header = header.join(".");
        let index = segs[depth - 1].1.unwrap_or(0);
        let mut seen = 0;
        let mut start = None;
        for (i, l) in lines.iter().enumerate() {
            let t = l.trim();
            if t == format!("[[{header}]]") || t == format!("[{header}]") {
                if seen == index {
                    start = Some(i);
                    break;
                }
                seen += 1;
            }
        }
        let Some(start) = start else { continue };
        best = Some(start + 1);
        // keys below the header, up to the next header
        let mut region_end = lines.len();
        for (i, l) in lines.iter().enumerate().skip(start + 1) {
            if l.trim_start().starts_with('[') {
                region_end = i;
                break;
            }
        }
        for (key, _) in &segs[depth..] {
            if let Some(i) = (start + 1..region_end).find(|&i| {
                let t = lines[i].trim_start();
                t.starts_with(key.as_str()) && t[key.len()..].trim_start().starts_with('=')
                    || t.contains(&format!("{key} ="))
                    || t.contains(&format!("{key}="))
            }) {
                best = Some(i + 1);
            }
        }
        break;
    }
    if best.is_none() {
        // a top-level key
        let key = &segs.last()?.0;
        best = lines
            .iter()
            .position(|l| l.trim_start().starts_with(key.as_str()))
            .map(|i| i + 1);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_keys_in_arrays_of_tables() {
        let t = "name = \"x\"\n[[network.patches]]\nname = \"a\"\nrows = 2\n[[network.patches]]\nname = \"b\"\nrows = 0\n";
        assert_eq!(line_of(t, "network.patches[1].rows"), Some(7));
        assert_eq!(line_of(t, "network.patches[0].name"), Some(3));
        assert_eq!(line_of(t, "network.patches[1]"), Some(5));
    }

    #[test]
    fn finds_inline_keys() {
        let t = "[network.interfaces]\nports = [ { patch = \"a\", row = 1, col = 1, port = 0 } ]\n";
        assert_eq!(line_of(t, "network.interfaces.ports[0].port"), Some(2));
    }
}
