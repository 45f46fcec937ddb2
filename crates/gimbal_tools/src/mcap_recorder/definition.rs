//! The `.msg` walker: declarations of an embedded definition, its
//! dependencies, and the full `ros2msg` text rosbag2 stores as a schema.

use std::collections::BTreeSet;

use super::DEFINITIONS;

/// `"pkg/msg/Name"` or `"pkg/Name"` → `("pkg", "Name")`.
pub(super) fn split_type(ros_type: &str) -> Option<(&str, &str)> {
    let mut parts = ros_type.split('/');
    let (pkg, mid, name, rest) = (parts.next()?, parts.next()?, parts.next(), parts.next());
    match (name, rest) {
        (None, None) => Some((pkg, mid)),
        (Some(name), None) if mid == "msg" => Some((pkg, name)),
        _ => None,
    }
}

/// The embedded `.msg` text of one type (`"pkg/msg/Name"` or `"pkg/Name"`).
pub fn definition_text(ros_type: &str) -> Option<&'static str> {
    let (pkg, name) = split_type(ros_type)?;
    DEFINITIONS.iter().find(|(t, _)| split_type(t) == Some((pkg, name))).map(|(_, text)| *text)
}

pub(super) const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "string", "wstring",
];

/// One declaration line of a `.msg` (field or constant).
pub(super) struct Decl<'a> {
    /// The type token, e.g. `float64[9]`, `string<=8`, `Vector3`.
    pub(super) ty: &'a str,
    pub(super) name: &'a str,
    pub(super) constant: bool,
}

impl Decl<'_> {
    /// The type without array suffix and string bound: `float64`, `Vector3`.
    pub(super) fn base(&self) -> &str {
        let end = self.ty.find(['[', '<']).unwrap_or(self.ty.len());
        &self.ty[..end]
    }
}

/// The declarations of a `.msg` text, comments and blank lines skipped.
pub(super) fn decls(text: &str) -> impl Iterator<Item = Decl<'_>> {
    text.lines().filter_map(|line| {
        let line = line.split('#').next().unwrap_or("").trim();
        let mut it = line.split_whitespace();
        let ty = it.next()?;
        let name = it.next()?;
        let constant = name.contains('=') || it.next().is_some_and(|t| t.starts_with('='));
        let name = name.split('=').next().unwrap_or(name);
        Some(Decl { ty, name, constant })
    })
}

/// `Vector3` in package `geometry_msgs` → `geometry_msgs/Vector3`.
pub(super) fn qualify(base: &str, pkg: &str) -> String {
    if base.contains('/') { base.to_string() } else { format!("{pkg}/{base}") }
}

/// The dependencies rosbag2 finds in a `.msg` (package-qualified `pkg/Name`,
/// sorted, primitives excluded), like its `parse_msg_dependencies`.
fn dependencies(text: &str, pkg: &str) -> BTreeSet<String> {
    decls(text)
        .map(|d| d.base().to_string())
        .filter(|b| !PRIMITIVES.contains(&b.as_str()))
        .map(|b| qualify(&b, pkg))
        .collect()
}

/// The complete definition of `ros_type` (`"pkg/msg/Name"` or `"pkg/Name"`)
/// in rosbag2's `ros2msg` encoding, exactly as rosbag2's
/// `LocalMessageDefinitionSource::get_full_text` assembles it: the type's
/// `.msg` text, then, depth first in sorted order, each dependency not yet
/// written as `"\n"` + 80 `'='` + `"\nMSG: pkg/Name\n"` + its `.msg` text.
/// `None` if a definition is not embedded.
pub fn message_definition(ros_type: &str) -> Option<String> {
    fn append(ty: &str, seen: &mut BTreeSet<String>, out: &mut String) -> Option<()> {
        let (pkg, _) = split_type(ty)?;
        let text = definition_text(ty)?;
        out.push_str(text);
        for dep in dependencies(text, pkg) {
            if seen.insert(dep.clone()) {
                out.push('\n');
                out.push_str(&"=".repeat(80));
                out.push_str("\nMSG: ");
                out.push_str(&dep);
                out.push('\n');
                append(&dep, seen, out)?;
            }
        }
        Some(())
    }
    let mut out = String::new();
    append(ros_type, &mut BTreeSet::new(), &mut out)?;
    Some(out)
}

/// The package-qualified types `ros_type` depends on, directly or not
/// (`pkg/msg/Name`, sorted). `None` if a definition is not embedded.
pub fn dependency_closure(ros_type: &str) -> Option<BTreeSet<String>> {
    let mut found = BTreeSet::new();
    let mut queue = vec![ros_type.to_string()];
    while let Some(ty) = queue.pop() {
        let (pkg, _) = split_type(&ty)?;
        for dep in dependencies(definition_text(&ty)?, pkg) {
            let (p, n) = split_type(&dep)?;
            if found.insert(format!("{p}/msg/{n}")) {
                queue.push(dep);
            }
        }
    }
    Some(found)
}
