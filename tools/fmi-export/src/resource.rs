//! The resource location handed to fmi2Instantiate is a URI; importers write it in several
//! ways (`file:///abs`, `file:/abs`, `file://localhost/abs`, `file:////abs`, percent-encoded).

use std::path::PathBuf;

/// Turns a `file:` URI (or, leniently, a plain absolute path) into a directory path.
/// Returns None for other schemes or an empty location.
pub fn resource_dir(location: &str) -> Option<PathBuf> {
    let location = location.trim();
    if location.is_empty() {
        return None;
    }
    let path = if let Some(rest) = strip_prefix_ignore_case(location, "file:") {
        let rest = rest.trim_start_matches('/');
        let rest = strip_prefix_ignore_case(rest, "localhost/").unwrap_or(rest);
        format!("/{rest}")
    } else if location.starts_with('/') {
        location.to_string()
    } else {
        return None;
    };
    Some(PathBuf::from(percent_decode(&path)))
}

fn strip_prefix_ignore_case<'a>(s: &'a str, prefix: &str) -> Option<&'a str> {
    if s.len() >= prefix.len()
        && s.is_char_boundary(prefix.len())
        && s[..prefix.len()].eq_ignore_ascii_case(prefix)
    {
        Some(&s[prefix.len()..])
    } else {
        None
    }
}

fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = |b: u8| (b as char).to_digit(16);
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_the_spellings_importers_use() {
        let want = Some(PathBuf::from("/tmp/my fmu/resources"));
        assert_eq!(resource_dir("file:///tmp/my%20fmu/resources"), want);
        assert_eq!(resource_dir("file:/tmp/my%20fmu/resources"), want);
        assert_eq!(resource_dir("file:////tmp/my%20fmu/resources"), want);
        assert_eq!(
            resource_dir("file://localhost/tmp/my%20fmu/resources"),
            want
        );
        assert_eq!(resource_dir("FILE:///tmp/my fmu/resources"), want);
        assert_eq!(resource_dir("/tmp/my fmu/resources"), want);
        assert_eq!(resource_dir(""), None);
        assert_eq!(resource_dir("http://example.org/x"), None);
        assert_eq!(resource_dir("file:///a%2"), Some(PathBuf::from("/a%2")));
    }
}
