//! ROS 2 names: rcl's lexer tokens, the node-name, namespace and topic-name
//! rules, and name expansion (`~`, substitutions, relative names).

/// A name token as rcl's lexer reads it: a letter or `_` first, then letters,
/// digits and `_`, never two `_` in a row.
pub(super) fn is_lexer_token(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.contains("__")
}

/// rmw's node-name rule: letters, digits, `_`; not empty, not starting with a
/// digit, at most 255 characters.
pub(super) fn validate_node_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("a node name must not be empty".into());
    }
    if name.len() > 255 {
        return Err("a node name must be at most 255 characters".into());
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(format!("a node name may only contain letters, digits and '_' (found '{c}')"));
    }
    if name.starts_with(|c: char| c.is_ascii_digit()) {
        return Err("a node name must not start with a digit".into());
    }
    Ok(())
}

/// Checks the tokens of an absolute name (namespace or fully qualified name)
/// after the leading `/`.
pub(super) fn validate_absolute_tokens(body: &str, what: &str) -> Result<(), String> {
    for token in body.split('/') {
        if token.is_empty() {
            return Err(format!("a {what} must not contain '//' or end with '/'"));
        }
        if let Some(c) = token.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
            return Err(format!("a {what} may only contain letters, digits, '_' and '/' (found '{c}')"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(format!("a {what} token must not start with a digit ('{token}')"));
        }
    }
    Ok(())
}

/// rmw's namespace rule: absolute; `/` alone or `/tok(/tok)*`.
pub(super) fn validate_namespace(ns: &str) -> Result<(), String> {
    let Some(body) = ns.strip_prefix('/') else {
        return Err("a namespace must be absolute (start with '/')".into());
    };
    if body.is_empty() {
        return Ok(());
    }
    validate_absolute_tokens(body, "namespace")
}

/// rmw's fully-qualified topic name rule.
pub(super) fn validate_full_name(name: &str) -> Result<(), String> {
    match name.strip_prefix('/') {
        Some(body) if !body.is_empty() => validate_absolute_tokens(body, "name"),
        _ => Err("a fully qualified name must be '/' followed by at least one token".into()),
    }
}

/// rcl's rule for a topic or service name as a node writes it (relative,
/// private `~/…`, or absolute; `{node}`, `{ns}`, `{namespace}` substitutions).
pub(super) fn validate_topic_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("a name must not be empty".into());
    }
    if name.ends_with('/') {
        return Err("a name must not end with '/'".into());
    }
    if name.contains("//") {
        return Err("a name must not contain '//'".into());
    }
    let mut in_braces = false;
    let mut token_start = true;
    for (i, c) in name.char_indices() {
        match c {
            '~' => {
                if i != 0 || !(name.len() == 1 || name[1..].starts_with('/')) {
                    return Err("'~' is only allowed first, as '~' or '~/…'".into());
                }
            }
            '{' if !in_braces => in_braces = true,
            '}' if in_braces => in_braces = false,
            '{' | '}' => return Err("unbalanced '{' '}' substitution".into()),
            '/' if !in_braces => {
                token_start = true;
                continue;
            }
            c if c.is_ascii_alphanumeric() || c == '_' => {
                if token_start && !in_braces && c.is_ascii_digit() {
                    return Err("a name token must not start with a digit".into());
                }
            }
            c => {
                return Err(format!(
                    "a name may only contain letters, digits, '_', '/', a leading '~' and \
                     {{substitutions}} (found '{c}')"
                ));
            }
        }
        token_start = false;
    }
    if in_braces {
        return Err("unbalanced '{' '}' substitution".into());
    }
    Ok(())
}

pub(super) fn join_ns(ns: &str, rest: &str) -> String {
    if ns == "/" { format!("/{rest}") } else { format!("{ns}/{rest}") }
}

/// rcl's `rcl_expand_topic_name`: substitutions, then `~` → `ns/node`, then
/// relative → `ns/name`; the result must be a valid fully qualified name.
pub(super) fn expand_name(name: &str, node: &str, ns: &str) -> Result<String, String> {
    validate_topic_name(name)?;
    let mut out = String::with_capacity(name.len() + ns.len() + node.len());
    let mut rest = name;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        let close = after.find('}').ok_or("unbalanced '{' '}' substitution")?;
        match &after[..close] {
            "node" => out.push_str(node),
            "ns" | "namespace" => out.push_str(ns),
            other => {
                return Err(format!("unknown substitution '{{{other}}}' (known: {{node}}, {{ns}}, {{namespace}})"));
            }
        }
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    let expanded = if let Some(after_tilde) = out.strip_prefix('~') {
        format!("{}{after_tilde}", join_ns(ns, node))
    } else if out.starts_with('/') {
        out
    } else {
        join_ns(ns, &out)
    };
    validate_full_name(&expanded)?;
    Ok(expanded)
}

/// The syntax rcl's remap parser accepts for a name: `[/|~/]tok(/tok)*`.
pub(super) fn check_remap_name(name: &str) -> Result<(), String> {
    if name.contains('*') {
        return Err("wildcards '*' and '**' are not implemented in ROS 2 remapping".into());
    }
    if name.contains('\\') {
        return Err("back-references are not implemented in ROS 2 remapping".into());
    }
    let body = name.strip_prefix("~/").or_else(|| name.strip_prefix('/')).unwrap_or(name);
    if body.is_empty() {
        return Err("a name must have at least one token".into());
    }
    for token in body.split('/') {
        if !is_lexer_token(token) {
            return Err(format!(
                "'{token}' is not a name token (a letter or '_' first, then letters, digits, \
                 '_', no '__'; names are token/token, optionally after '/' or '~/')"
            ));
        }
    }
    Ok(())
}
