//! Variable names and patterns.
//!
//! Problem files name model variables the way `hilltop-model` does: a coordinate `q` and its
//! speed `q_dot`; a muscle `m`'s activation `m_a`, normalized fiber length `m_l` (= L_CC / L_o)
//! and excitation `m_e`; an actuator's control by the actuator's name. Where a list of names is
//! accepted, `*` matches any (possibly empty) text: `"*_a"` is every activation.
//!
//! A name or pattern may carry a kind, `kind:pattern` (`"fiber:*_l"`: fiber lengths only). A
//! pattern without a kind must match variables of one kind only: `"*_l"` on a model with a
//! coordinate `knee_angle_l` is an error listing the matches by kind, not a silent change of
//! the coordinate. `any:` matches across kinds on purpose.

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

/// What a variable is; the `kind:` prefix of a scoped name or pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum Kind {
    /// Generalized coordinate `q` [rad or m].
    Coordinate,
    /// Coordinate speed `q_dot` [rad/s or m/s].
    Speed,
    /// Muscle activation `m_a`.
    Activation,
    /// Normalized fiber length `m_l` (`L_CC / L_o`).
    Fiber,
    /// Muscle excitation `m_e` (control).
    Excitation,
    /// Actuator control.
    Actuator,
    /// Static parameter (none in problem files yet; fit files' fitted fields).
    Parameter,
}

impl Kind {
    /// Every kind, in the order messages list them.
    pub const ALL: [Kind; 7] = [
        Kind::Coordinate,
        Kind::Speed,
        Kind::Activation,
        Kind::Fiber,
        Kind::Excitation,
        Kind::Actuator,
        Kind::Parameter,
    ];

    /// The prefix written in problem files (`fiber` in `"fiber:*_l"`).
    pub fn prefix(self) -> &'static str {
        match self {
            Kind::Coordinate => "coordinate",
            Kind::Speed => "speed",
            Kind::Activation => "activation",
            Kind::Fiber => "fiber",
            Kind::Excitation => "excitation",
            Kind::Actuator => "actuator",
            Kind::Parameter => "parameter",
        }
    }

    /// Plural for messages.
    pub fn plural(self) -> &'static str {
        match self {
            Kind::Coordinate => "coordinates",
            Kind::Speed => "speeds",
            Kind::Activation => "activations",
            Kind::Fiber => "fiber lengths",
            Kind::Excitation => "excitations",
            Kind::Actuator => "actuators",
            Kind::Parameter => "parameters",
        }
    }
}

/// Which kinds a name or pattern may match.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// No prefix: a pattern must match one kind only.
    Unscoped,
    /// `kind:`: that kind only.
    Kind(Kind),
    /// `any:`: every kind, on purpose.
    Any,
}

/// A name or pattern split into its scope and the text matched against names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scoped<'a> {
    /// The prefix.
    pub scope: Scope,
    /// The name or pattern after the prefix.
    pub text: &'a str,
}

/// Splits `key` into `kind:` prefix and pattern. Text before the first `:` that is not a kind
/// or `any` is an error message (names of the model never contain `:`).
pub fn parse_scoped(key: &str) -> Result<Scoped<'_>, String> {
    let Some((pre, rest)) = key.split_once(':') else {
        return Ok(Scoped {
            scope: Scope::Unscoped,
            text: key,
        });
    };
    let scope = if pre == "any" {
        Scope::Any
    } else if let Some(k) = Kind::ALL.iter().find(|k| k.prefix() == pre) {
        Scope::Kind(*k)
    } else {
        return Err(format!(
            "unknown kind `{pre}` in `{key}`; expected `<kind>:<pattern>` with kind one of {}, \
             or `any`",
            Kind::ALL
                .iter()
                .map(|k| format!("`{}`", k.prefix()))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    };
    Ok(Scoped { scope, text: rest })
}

/// Matches grouped by kind for messages: `coordinates hip_l, knee_l; fiber lengths m_l_l`.
pub fn by_kind(hits: &[(Kind, &str)]) -> String {
    let mut parts = Vec::new();
    for k in Kind::ALL {
        let names: Vec<&str> = hits
            .iter()
            .filter(|(hk, _)| *hk == k)
            .map(|(_, n)| *n)
            .collect();
        if !names.is_empty() {
            parts.push(format!("{} {}", k.plural(), names.join(", ")));
        }
    }
    parts.join("; ")
}

/// Whether `s` contains a wildcard.
pub fn is_pattern(s: &str) -> bool {
    s.contains('*')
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
    }

    #[test]
    fn scopes() {
        let s = parse_scoped("fiber:*_l").unwrap();
        assert_eq!((s.scope, s.text), (Scope::Kind(Kind::Fiber), "*_l"));
        let s = parse_scoped("*_l").unwrap();
        assert_eq!((s.scope, s.text), (Scope::Unscoped, "*_l"));
        assert_eq!(parse_scoped("any:*").unwrap().scope, Scope::Any);
        assert!(
            parse_scoped("fibre:*_l")
                .unwrap_err()
                .starts_with("unknown kind `fibre`")
        );
        assert_eq!(
            by_kind(&[(Kind::Fiber, "m_l_l"), (Kind::Coordinate, "knee_l")]),
            "coordinates knee_l; fiber lengths m_l_l"
        );
    }
}
