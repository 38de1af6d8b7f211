//! Variable names and patterns.
//!
//! Problem files name model variables the way `hilltop-model` does: a coordinate `q` and its
//! speed `q_dot`; a muscle `m`'s activation `m_a`, normalized fiber length `m_l` (= L_CC / L_o)
//! and excitation `m_e`; an actuator's control by the actuator's name. Where a list of names is
//! accepted, `*` matches any (possibly empty) text: `"*_a"` is every activation.

/// Whether `pattern` (with `*` wildcards) matches `name`; returns the text the first `*`
/// matched (empty if the pattern has none).
pub fn matches<'a>(pattern: &str, name: &'a str) -> Option<&'a str> {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return (pattern == name).then_some("");
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if name.len() < first.len() + last.len() || !name.starts_with(first) || !name.ends_with(last) {
        return None;
    }
    let inner = &name[first.len()..name.len() - last.len()];
    // Middle parts in order, leftmost placement (greedy for the first capture would also do:
    // with one `*` there are no middle parts).
    let mut pos = 0;
    let mut capture_end = None;
    for (i, mid) in parts[1..parts.len() - 1].iter().enumerate() {
        let found = inner[pos..].find(mid)?;
        if i == 0 {
            capture_end = Some(pos + found);
        }
        pos += found + mid.len();
    }
    let cap = match capture_end {
        Some(e) => &inner[..e],
        None => inner,
    };
    Some(cap)
}

/// Whether `s` contains a wildcard.
pub fn is_pattern(s: &str) -> bool {
    s.contains('*')
}

/// Every name of `names` that `pattern` matches, with its capture, in `names` order.
pub fn expand<'a>(pattern: &str, names: &'a [String]) -> Vec<(usize, &'a str)> {
    names
        .iter()
        .enumerate()
        .filter_map(|(i, n)| matches(pattern, n).map(|c| (i, c)))
        .collect()
}

/// `pattern` with its (single) `*` replaced by `capture`.
pub fn substitute(pattern: &str, capture: &str) -> String {
    pattern.replacen('*', capture, 1)
}

/// A short list of names for messages (`a, b, c, ... (12 in all)`).
pub fn list(names: &[String]) -> String {
    const MAX: usize = 12;
    if names.len() <= MAX {
        names.join(", ")
    } else {
        format!("{}, ... ({} in all)", names[..MAX].join(", "), names.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns() {
        assert_eq!(matches("q", "q"), Some(""));
        assert_eq!(matches("q", "q_dot"), None);
        assert_eq!(matches("*_a", "soleus_r_a"), Some("soleus_r"));
        assert_eq!(matches("*_a", "soleus_r_l"), None);
        assert_eq!(matches("*", "anything"), Some("anything"));
        assert_eq!(matches("hip_*_r", "hip_flexion_r"), Some("flexion"));
        assert_eq!(matches("*_r_*", "knee_angle_r_dot"), Some("knee_angle"));
        assert_eq!(matches("a*b", "ab"), Some(""));
        assert_eq!(matches("ab*ba", "aba"), None);
        assert_eq!(substitute("*_l", "hip_flexion"), "hip_flexion_l");
        let names: Vec<String> = ["q", "q_dot", "m1_a", "m2_a"].map(String::from).to_vec();
        assert_eq!(expand("*_a", &names), vec![(2, "m1"), (3, "m2")]);
    }
}
