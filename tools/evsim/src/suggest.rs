//! "Did you mean": the names closest to a misspelt one (an instance, a parameter, a
//! procedure, a parameter set), for the error that refuses it.
//!
//! A candidate is close when it differs only in case, when it is within a small edit
//! distance (Damerau-Levenshtein, case-insensitive: at most one edit per three characters,
//! at least one), when one of its `.`/`_`/`-` segments is the word (`pressure` finds
//! `tyre.pressure`), or when its description has the word (`mass` finds `m`, "Vehicle mass
//! (including driver)"). Only the best of these kinds is named (and among edits only the
//! fewest), at most three names.

/// At most this many suggestions.
const MAX: usize = 3;

fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

/// A word and its singular (`masses` and `mass` match), for description matches.
fn same_word(a: &str, b: &str) -> bool {
    let stem = |w: &str| {
        w.strip_suffix('s')
            .filter(|s| s.len() >= 3)
            .map(str::to_string)
    };
    a == b || stem(a).as_deref() == Some(b) || stem(b).as_deref() == Some(a)
}

/// The candidates closest to `wrong`, best first; each candidate is (name, description).
pub fn closest<'a>(
    wrong: &str,
    candidates: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> Vec<String> {
    let lower = wrong.to_lowercase();
    let limit = (wrong.chars().count() / 3).max(1);
    let wrong_words: Vec<String> = words(wrong).into_iter().filter(|w| w.len() >= 3).collect();
    // (rank, distance, position): rank 0 case only, 1 edits, 2 a segment, 3 the description
    let mut scored: Vec<(u8, usize, usize, &str)> = Vec::new();
    for (position, (name, description)) in candidates.into_iter().enumerate() {
        if name == wrong {
            continue;
        }
        let name_lower = name.to_lowercase();
        let distance = strsim::damerau_levenshtein(&lower, &name_lower);
        let rank = if name_lower == lower {
            0
        } else if distance <= limit {
            1
        } else if wrong_words
            .iter()
            .any(|w| name_lower.split(['.', '_', '-']).any(|s| s == w))
        {
            2
        } else if wrong_words
            .iter()
            .any(|w| words(description).iter().any(|d| same_word(w, d)))
        {
            3
        } else {
            continue;
        };
        scored.push((rank, distance, position, name));
    }
    scored.sort();
    // only the best kind of match (a case-only match hides every one-letter edit)
    let best = scored
        .first()
        .map(|&(rank, distance, _, _)| (rank, distance));
    let mut out: Vec<String> = Vec::new();
    for (rank, distance, _, name) in scored {
        if Some(rank) != best.map(|b| b.0) || (rank == 1 && Some(distance) != best.map(|b| b.1)) {
            break;
        }
        if !out.iter().any(|n| n == name) {
            out.push(name.to_string());
        }
        if out.len() == MAX {
            break;
        }
    }
    out
}

/// `; did you mean 'a'?` (or `'a' or 'b'`) for the closest candidates, or an empty string.
pub fn did_you_mean<'a>(
    wrong: &str,
    candidates: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> String {
    let names: Vec<String> = closest(wrong, candidates)
        .iter()
        .map(|n| format!("'{n}'"))
        .collect();
    match names.split_last() {
        None => String::new(),
        Some((last, [])) => format!("; did you mean {last}?"),
        Some((last, rest)) => format!("; did you mean {} or {last}?", rest.join(", ")),
    }
}

/// [`did_you_mean`] for names without descriptions.
pub fn did_you_mean_name<'a>(wrong: &str, names: impl IntoIterator<Item = &'a str>) -> String {
    did_you_mean(wrong, names.into_iter().map(|n| (n, "")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const VEHICLE: &[(&str, &str)] = &[
        ("m", "Vehicle mass (including driver)"),
        ("C_d", "Aerodynamic drag coefficient"),
        ("A_f", "Frontal area"),
        (
            "tyre.pressure",
            "Tyre pressure (used in kPa inside SAE J2452)",
        ),
        ("r_wheel", "Wheel radius"),
    ];

    #[test]
    fn by_case_edits_segments_and_description_words() {
        let v = || VEHICLE.iter().copied();
        assert_eq!(closest("M", v()), ["m"]);
        assert_eq!(closest("c_d", v()), ["C_d"]);
        assert_eq!(closest("Cd", v()), ["C_d"]);
        assert_eq!(closest("mass", v()), ["m"]);
        assert_eq!(closest("pressure", v()), ["tyre.pressure"]);
        assert_eq!(closest("tyre.presure", v()), ["tyre.pressure"]);
        assert_eq!(closest("r_wheels", v()), ["r_wheel"]);
        assert!(closest("zzz", v()).is_empty());
        // the exact name is no suggestion for itself
        assert!(closest("m", v()).is_empty());
    }

    #[test]
    fn the_message_names_at_most_three() {
        let procedures = ["wltc", "city", "consecutive", "stp", "custom"];
        assert_eq!(
            did_you_mean_name("WLTC", procedures),
            "; did you mean 'wltc'?"
        );
        assert_eq!(
            did_you_mean_name("citty", procedures),
            "; did you mean 'city'?"
        );
        assert_eq!(did_you_mean_name("highway", procedures), "");
        assert_eq!(
            did_you_mean_name("mamba", ["mamba-seed", "mamba-wltp"]),
            "; did you mean 'mamba-seed' or 'mamba-wltp'?"
        );
        assert_eq!(
            did_you_mean_name("mamba-sed", ["mamba-seed", "mamba-wltp"]),
            "; did you mean 'mamba-seed'?"
        );
        assert_eq!(
            did_you_mean_name("M", ["m", "f", "r"]),
            "; did you mean 'm'?"
        );
        let many = ["ab1", "ab2", "ab3", "ab4"];
        assert_eq!(
            did_you_mean_name("ab", many),
            "; did you mean 'ab1', 'ab2' or 'ab3'?"
        );
    }
}
