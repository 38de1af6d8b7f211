//! Small helpers over roxmltree: element paths with line numbers, child lookup, numbers.

use roxmltree::{Document, Node};

use crate::error::{Location, OsimError};

/// Location of a node: its element path (named elements as `Tag[name]`) and text position.
pub fn location(doc: &Document, node: Node) -> Location {
    let mut parts: Vec<String> = node
        .ancestors()
        .filter(|n| n.is_element())
        .map(|n| match n.attribute("name") {
            Some(name) => format!("{}[{name}]", n.tag_name().name()),
            None => n.tag_name().name().to_string(),
        })
        .collect();
    parts.reverse();
    let pos = doc.text_pos_at(node.range().start);
    Location {
        path: format!("/{}", parts.join("/")),
        line: pos.row,
        column: pos.col,
    }
}

/// The first element child with this tag.
pub fn child<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// Element children.
pub fn elements<'a, 'i>(node: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children().filter(|c| c.is_element())
}

/// Element children of `<tag><objects>...</objects></tag>` (an OpenSim set), empty if absent.
pub fn set_objects<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Vec<Node<'a, 'i>> {
    child(node, tag)
        .and_then(|s| child(s, "objects"))
        .map(|o| elements(o).collect())
        .unwrap_or_default()
}

/// Trimmed text of a child element, if present.
pub fn text<'a>(node: Node<'a, '_>, tag: &str) -> Option<&'a str> {
    child(node, tag).map(|c| c.text().unwrap_or("").trim())
}

/// The `name` attribute (empty string when absent).
pub fn name<'a>(node: Node<'a, '_>) -> &'a str {
    node.attribute("name").unwrap_or("")
}

/// Parses whitespace-separated numbers of a child element; `None` if the element is absent.
pub fn numbers_opt(doc: &Document, node: Node, tag: &str) -> Result<Option<Vec<f64>>, OsimError> {
    let Some(c) = child(node, tag) else {
        return Ok(None);
    };
    let t = c.text().unwrap_or("").trim();
    let mut out = Vec::new();
    for tok in t.split_whitespace() {
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => out.push(v),
            _ => {
                return Err(OsimError::BadValue {
                    at: location(doc, c),
                    found: t.to_string(),
                    expected: "a list of finite numbers".into(),
                });
            }
        }
    }
    Ok(Some(out))
}

/// Exactly `n` numbers from a child element, or `default` when the element is absent.
pub fn fixed<const N: usize>(
    doc: &Document,
    node: Node,
    tag: &str,
    default: Option<[f64; N]>,
) -> Result<[f64; N], OsimError> {
    match numbers_opt(doc, node, tag)? {
        Some(v) => v.as_slice().try_into().map_err(|_| OsimError::BadValue {
            at: location(doc, child(node, tag).unwrap_or(node)),
            found: text(node, tag).unwrap_or("").to_string(),
            expected: format!("{N} number(s)"),
        }),
        None => default.ok_or_else(|| OsimError::Missing {
            at: location(doc, node),
            what: format!("<{tag}>"),
        }),
    }
}

/// One number (a child element), or `default` when absent.
pub fn number(
    doc: &Document,
    node: Node,
    tag: &str,
    default: Option<f64>,
) -> Result<f64, OsimError> {
    Ok(fixed::<1>(doc, node, tag, default.map(|d| [d]))?[0])
}

/// A boolean child element (`true`/`false`), `default` when absent.
pub fn boolean(doc: &Document, node: Node, tag: &str, default: bool) -> Result<bool, OsimError> {
    match text(node, tag) {
        None => Ok(default),
        Some("true") | Some("1") => Ok(true),
        Some("false") | Some("0") => Ok(false),
        Some(other) => Err(OsimError::BadValue {
            at: location(doc, child(node, tag).unwrap_or(node)),
            found: other.to_string(),
            expected: "true or false".into(),
        }),
    }
}

/// The last segment of a component path (`/bodyset/femur_r` -> `femur_r`, `../ground` ->
/// `ground`).
pub fn last_segment(path: &str) -> &str {
    path.trim()
        .trim_end_matches('/')
        .rsplit('/')
        .next()
        .unwrap_or("")
}
