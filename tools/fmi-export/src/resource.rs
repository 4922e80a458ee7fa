//! The resource location handed to fmi2Instantiate is a URI; importers write it in several
//! ways (`file:///abs`, `file:/abs`, `file://localhost/abs`, `file:////abs`, percent-encoded).
//! Windows importers send the drive in the path (`file:///C:/Users/x/...`, or `C%3A`), which
//! is the path `C:/Users/x/...` there: the slash before the drive belongs to the URI, not to
//! the path. Both platforms' rules are one function, so Linux tests check Windows' too.

use std::path::PathBuf;

/// Whose paths a location is turned into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathStyle {
    Unix,
    Windows,
}

impl PathStyle {
    /// The style of the platform this FMU binary runs on.
    pub const NATIVE: PathStyle = if cfg!(windows) {
        PathStyle::Windows
    } else {
        PathStyle::Unix
    };
}

/// Turns a `file:` URI (or, leniently, a plain absolute path) into a directory path of this
/// platform. Returns None for other schemes or an empty location.
pub fn resource_dir(location: &str) -> Option<PathBuf> {
    resource_path(location, PathStyle::NATIVE).map(PathBuf::from)
}

/// `resource_dir` for either platform's paths, as text (forward slashes kept: Windows
/// accepts them).
pub fn resource_path(location: &str, style: PathStyle) -> Option<String> {
    let location = location.trim();
    if location.is_empty() {
        return None;
    }
    let Some(rest) = strip_prefix_ignore_case(location, "file:") else {
        // A plain path, if absolute.
        return is_absolute(location, style).then(|| location.to_string());
    };
    // file://authority/path: the authority is empty or localhost for a local file; another
    // host is a UNC share on Windows. file:/path and file:////path have no authority.
    let (host, path) = match rest.strip_prefix("//") {
        Some(after) if !after.starts_with('/') => {
            let end = after.find('/').unwrap_or(after.len());
            let host = percent_decode(&after[..end]);
            if host.eq_ignore_ascii_case("localhost") {
                (None, &after[end..])
            } else {
                (Some(host), &after[end..])
            }
        }
        _ => (None, rest),
    };
    let path = format!("/{}", percent_decode(path.trim_start_matches('/')));
    Some(match (style, host) {
        (PathStyle::Windows, Some(host)) => format!("//{host}{path}"),
        // Leniently, as before: an unknown host on Unix is taken as the path's first part.
        (PathStyle::Unix, Some(host)) => format!("/{host}{path}"),
        (PathStyle::Windows, None) if has_drive(&path[1..]) => {
            // "/C:/x" and the old "/C|/x" spelling are C:/x.
            format!("{}:{}", &path[1..2], &path[3..])
        }
        (_, None) => path,
    })
}

/// `C:` followed by the end or a separator (`|` is the drive colon of old file URIs).
fn has_drive(path: &str) -> bool {
    let b = path.as_bytes();
    b.len() >= 2
        && b[0].is_ascii_alphabetic()
        && (b[1] == b':' || b[1] == b'|')
        && (b.len() == 2 || b[2] == b'/' || b[2] == b'\\')
}

fn is_absolute(path: &str, style: PathStyle) -> bool {
    match style {
        PathStyle::Unix => path.starts_with('/'),
        PathStyle::Windows => {
            has_drive(path) && !path[1..].starts_with('|')
                || path.starts_with("\\\\")
                || path.starts_with("//")
        }
    }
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
    use PathStyle::{Unix, Windows};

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

    /// What Windows importers send (Dymola, FMPy and OMSimulator on Windows write
    /// `file:///C:/...`; others percent-encode the colon or name localhost).
    #[test]
    fn windows_drive_letters_lose_the_uri_slash() {
        let want = Some("C:/Users/x/AppData/Local/Temp/my fmu/resources".to_string());
        for location in [
            "file:///C:/Users/x/AppData/Local/Temp/my%20fmu/resources",
            "file:/C:/Users/x/AppData/Local/Temp/my%20fmu/resources",
            "file:///C%3A/Users/x/AppData/Local/Temp/my%20fmu/resources",
            "file:///C%3a/Users/x/AppData/Local/Temp/my fmu/resources",
            "file://localhost/C:/Users/x/AppData/Local/Temp/my%20fmu/resources",
            "file://LOCALHOST/C%3A/Users/x/AppData/Local/Temp/my%20fmu/resources",
            "file:///C|/Users/x/AppData/Local/Temp/my%20fmu/resources",
            "C:/Users/x/AppData/Local/Temp/my fmu/resources",
        ] {
            assert_eq!(resource_path(location, Windows), want, "{location}");
        }
        assert_eq!(
            resource_path("file:///d:/", Windows),
            Some("d:/".to_string())
        );
        assert_eq!(resource_path("file:///D:", Windows), Some("D:".to_string()));
        assert_eq!(
            resource_path(r"C:\Temp\fmu\resources", Windows),
            Some(r"C:\Temp\fmu\resources".to_string())
        );
        // A share on another host is a UNC path.
        assert_eq!(
            resource_path("file://server/share/my%20fmu/resources", Windows),
            Some("//server/share/my fmu/resources".to_string())
        );
        // Not drives: a longer first segment, a relative path, another scheme.
        assert_eq!(
            resource_path("file:///Cx:/a", Windows),
            Some("/Cx:/a".to_string())
        );
        assert_eq!(resource_path("C:relative", Windows), None);
        assert_eq!(resource_path("relative/dir", Windows), None);
        assert_eq!(resource_path("http://example.org/C:/x", Windows), None);
    }

    /// The same URIs on Unix: the drive is an ordinary first path segment, decoded the same.
    #[test]
    fn unix_keeps_the_slash_and_decodes_the_same() {
        for location in [
            "file:///C:/Users/x/my%20fmu",
            "file:///C%3A/Users/x/my%20fmu",
            "file://localhost/C%3A/Users/x/my fmu",
        ] {
            assert_eq!(
                resource_path(location, Unix),
                Some("/C:/Users/x/my fmu".to_string()),
                "{location}"
            );
        }
        assert_eq!(
            resource_path("file://localhost/tmp/a%20b", Unix),
            Some("/tmp/a b".to_string())
        );
        assert_eq!(resource_path("C:/Users/x", Unix), None);
    }
}
