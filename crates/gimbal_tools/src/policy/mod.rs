//! SROS2 access-control policies: the DDS permissions document that
//! `ros2 security create_permission` makes from a policy XML, without the
//! `ros2 security` CLI, for `launch_scripts/keystore.sh`.
//!
//! The translation is sros2's `policy/templates/dds/permissions.xsl`,
//! rewritten: one `<grant>` per enclave's `<profiles>`, subject
//! `CN=<enclave path>`, a `<deny_rule>` with every `DENY` and an
//! `<allow_rule>` with every `ALLOW` (deny first, as the DDS Security
//! builtin plugin takes the first rule that matches), the rule for
//! `ros_discovery_info` that sros2 adds for rmw_fastrtps and
//! rmw_cyclonedds, `<default>DENY`.
//! ROS names become DDS topic names as rmw does: topics `rt<fqn>`, a
//! service's request `rq<fqn>Request` and reply `rr<fqn>Reply`, an action's
//! five (`send_goal`, `cancel_goal`, `get_result` services, `feedback` and
//! `status` topics). A name starting with `/` is absolute, `~` is the
//! node's private namespace (`<ns>/<node>`), anything else is relative to
//! the profile's `ns`. Names may carry the DDS Security wildcards (`*`,
//! `?`, `[...]`), which pass through as sros2 passes them.
//!
//! The policy is checked before anything is written: an unknown element or
//! attribute, a qualifier other than `ALLOW`/`DENY`, a name that is empty
//! or holds characters no ROS name can, `xi:include` (sros2 resolves it, we
//! do not: inline the included profile) are refused with the element and
//! its line.

use std::collections::BTreeSet;
use std::fmt::Write as _;

/// Why a policy was refused.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// Not well-formed XML.
    #[error("policy: not well-formed XML: {0}")]
    Xml(String),
    /// Well-formed, but not a policy this translation accepts.
    #[error("policy line {line}: {what}")]
    Invalid {
        /// 1-based line of the offending element.
        line: u32,
        /// What is wrong, naming the element, attribute and value.
        what: String,
    },
    /// An enclave asked for that the policy does not have.
    #[error("policy has no enclave {0:?} (it has {1})")]
    NoEnclave(String, String),
}

/// A whole policy: its enclaves in document order.
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    /// `<enclave path=...>` elements.
    pub enclaves: Vec<Enclave>,
}

/// One enclave: the identity of one process in the keystore.
#[derive(Debug, Clone, PartialEq)]
pub struct Enclave {
    /// `/a/b`: the keystore folder `enclaves/a/b` and the certificate's CN.
    pub path: String,
    /// One grant per `<profiles>` element.
    pub grants: Vec<Vec<Profile>>,
}

/// `<profile ns=... node=...>`: what one node of the enclave may do.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// The node's namespace.
    pub ns: String,
    /// The node's name.
    pub node: String,
    /// Its `<topics>`, `<services>` and `<actions>` elements.
    pub rules: Vec<Rule>,
}

/// Which kind of names a rule lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `<topics>`, qualifiers `publish`, `subscribe`.
    Topics,
    /// `<services>`, qualifiers `request`, `reply`.
    Services,
    /// `<actions>`, qualifiers `call`, `execute`.
    Actions,
}

impl Kind {
    fn element(self) -> &'static str {
        match self {
            Kind::Topics => "topics",
            Kind::Services => "services",
            Kind::Actions => "actions",
        }
    }

    fn item(self) -> &'static str {
        match self {
            Kind::Topics => "topic",
            Kind::Services => "service",
            Kind::Actions => "action",
        }
    }

    fn verbs(self) -> [&'static str; 2] {
        match self {
            Kind::Topics => ["publish", "subscribe"],
            Kind::Services => ["request", "reply"],
            Kind::Actions => ["call", "execute"],
        }
    }
}

/// One `<topics publish="ALLOW">` (or services, actions) element.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// What it lists.
    pub kind: Kind,
    /// The verbs it qualifies, with `true` for ALLOW and `false` for DENY.
    pub verbs: Vec<(&'static str, bool)>,
    /// The names as written.
    pub names: Vec<String>,
}

fn line(doc: &roxmltree::Document, n: roxmltree::Node) -> u32 {
    doc.text_pos_at(n.range().start).row
}

fn invalid(doc: &roxmltree::Document, n: roxmltree::Node, what: String) -> PolicyError {
    PolicyError::Invalid { line: line(doc, n), what }
}

/// Element children, refusing text other than whitespace and `xi:include`.
fn children<'a, 'i>(
    doc: &roxmltree::Document<'i>,
    n: roxmltree::Node<'a, 'i>,
) -> Result<Vec<roxmltree::Node<'a, 'i>>, PolicyError> {
    let mut out = Vec::new();
    for c in n.children() {
        if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
            return Err(invalid(
                doc,
                c,
                format!("text {:?} inside <{}>", c.text().unwrap_or("").trim(), n.tag_name().name()),
            ));
        }
        if !c.is_element() {
            continue;
        }
        if c.tag_name().name() == "include" {
            return Err(invalid(
                doc,
                c,
                "xi:include is not supported: inline the included profile (sros2's common/node.xml)".into(),
            ));
        }
        out.push(c);
    }
    Ok(out)
}

fn only_attributes(doc: &roxmltree::Document, n: roxmltree::Node, allowed: &[&str]) -> Result<(), PolicyError> {
    for a in n.attributes() {
        if a.namespace().is_none() && !allowed.contains(&a.name()) {
            return Err(invalid(
                doc,
                n,
                format!(
                    "<{}> has an unknown attribute {}={:?} (allowed: {})",
                    n.tag_name().name(),
                    a.name(),
                    a.value(),
                    if allowed.is_empty() { "none".to_owned() } else { allowed.join(", ") }
                ),
            ));
        }
    }
    Ok(())
}

fn required<'a>(doc: &roxmltree::Document, n: roxmltree::Node<'a, '_>, attr: &str) -> Result<&'a str, PolicyError> {
    n.attribute(attr).ok_or_else(|| invalid(doc, n, format!("<{}> needs the attribute {attr}", n.tag_name().name())))
}

/// Whether `s` is a ROS name (or namespace) pattern: letters, digits, `_`,
/// `/`, `~` and the wildcards `*?[]`.
fn name_ok(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_/~*?[]!".contains(c))
}

impl Policy {
    /// Parses and checks a policy document.
    ///
    /// # Errors
    /// [`PolicyError`] naming the line, element, attribute and value.
    pub fn parse(xml: &str) -> Result<Policy, PolicyError> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| PolicyError::Xml(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "policy" {
            return Err(invalid(&doc, root, format!("the root element is <{}>, not <policy>", root.tag_name().name())));
        }
        only_attributes(&doc, root, &["version"])?;
        let mut enclaves = Vec::new();
        for es in children(&doc, root)? {
            if es.tag_name().name() != "enclaves" {
                return Err(invalid(
                    &doc,
                    es,
                    format!("<{}> inside <policy> (expected <enclaves>)", es.tag_name().name()),
                ));
            }
            only_attributes(&doc, es, &[])?;
            for e in children(&doc, es)? {
                enclaves.push(Self::enclave(&doc, e)?);
            }
        }
        if enclaves.is_empty() {
            return Err(invalid(&doc, root, "the policy has no <enclave>".into()));
        }
        let mut seen = BTreeSet::new();
        for e in &enclaves {
            if !seen.insert(&e.path) {
                return Err(PolicyError::Invalid { line: 0, what: format!("enclave {:?} is given twice", e.path) });
            }
        }
        Ok(Policy { enclaves })
    }

    fn enclave(doc: &roxmltree::Document, e: roxmltree::Node) -> Result<Enclave, PolicyError> {
        if e.tag_name().name() != "enclave" {
            return Err(invalid(doc, e, format!("<{}> inside <enclaves> (expected <enclave>)", e.tag_name().name())));
        }
        only_attributes(doc, e, &["path"])?;
        let path = required(doc, e, "path")?;
        let segments_ok = path.len() > 1
            && path.starts_with('/')
            && !path.ends_with('/')
            && path[1..].split('/').all(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
        if !segments_ok {
            return Err(invalid(
                doc,
                e,
                format!("enclave path={path:?} is not an absolute ROS namespace like /gimbal_controller"),
            ));
        }
        let mut grants = Vec::new();
        for ps in children(doc, e)? {
            if ps.tag_name().name() != "profiles" {
                return Err(invalid(
                    doc,
                    ps,
                    format!("<{}> inside <enclave> (expected <profiles>)", ps.tag_name().name()),
                ));
            }
            only_attributes(doc, ps, &[])?;
            let mut profiles = Vec::new();
            for p in children(doc, ps)? {
                profiles.push(Self::profile(doc, p)?);
            }
            if profiles.is_empty() {
                return Err(invalid(doc, ps, format!("<profiles> of enclave {path} has no <profile>")));
            }
            grants.push(profiles);
        }
        if grants.is_empty() {
            return Err(invalid(doc, e, format!("enclave {path} has no <profiles>")));
        }
        Ok(Enclave { path: path.to_owned(), grants })
    }

    fn profile(doc: &roxmltree::Document, p: roxmltree::Node) -> Result<Profile, PolicyError> {
        if p.tag_name().name() != "profile" {
            return Err(invalid(doc, p, format!("<{}> inside <profiles> (expected <profile>)", p.tag_name().name())));
        }
        only_attributes(doc, p, &["ns", "node"])?;
        let (ns, node) = (required(doc, p, "ns")?, required(doc, p, "node")?);
        if !ns.starts_with('/') || !name_ok(ns) {
            return Err(invalid(doc, p, format!("profile ns={ns:?} is not an absolute namespace")));
        }
        if !name_ok(node) || node.contains('/') || node.contains('~') {
            return Err(invalid(doc, p, format!("profile node={node:?} is not a node name")));
        }
        let mut rules = Vec::new();
        for r in children(doc, p)? {
            let kind = match r.tag_name().name() {
                "topics" => Kind::Topics,
                "services" => Kind::Services,
                "actions" => Kind::Actions,
                other => {
                    return Err(invalid(
                        doc,
                        r,
                        format!("<{other}> inside <profile> (expected <topics>, <services> or <actions>)"),
                    ));
                }
            };
            only_attributes(doc, r, &kind.verbs())?;
            let mut verbs = Vec::new();
            for v in kind.verbs() {
                match r.attribute(v) {
                    None => {}
                    Some("ALLOW") => verbs.push((v, true)),
                    Some("DENY") => verbs.push((v, false)),
                    Some(x) => {
                        return Err(invalid(doc, r, format!("<{}> {v}={x:?}: must be ALLOW or DENY", kind.element())));
                    }
                }
            }
            if verbs.is_empty() {
                return Err(invalid(
                    doc,
                    r,
                    format!("<{}> qualifies nothing (give {} or {})", kind.element(), kind.verbs()[0], kind.verbs()[1]),
                ));
            }
            let mut names = Vec::new();
            for n in children(doc, r)? {
                if n.tag_name().name() != kind.item() {
                    return Err(invalid(
                        doc,
                        n,
                        format!("<{}> inside <{}> (expected <{}>)", n.tag_name().name(), kind.element(), kind.item()),
                    ));
                }
                only_attributes(doc, n, &[])?;
                let name = n.text().unwrap_or("").trim();
                // `~` only first, and followed by `/` or nothing.
                let tilde_ok = || {
                    let rest = name.strip_prefix('~').unwrap_or(name);
                    !rest.contains('~') && (rest.len() == name.len() || rest.is_empty() || rest.starts_with('/'))
                };
                if !name_ok(name) || !tilde_ok() || name.ends_with('/') || name.contains("//") {
                    return Err(invalid(
                        doc,
                        n,
                        format!("<{}>{name}</{}> is not a ROS name", kind.item(), kind.item()),
                    ));
                }
                names.push(name.to_owned());
            }
            if names.is_empty() {
                return Err(invalid(doc, r, format!("<{}> lists no <{}>", kind.element(), kind.item())));
            }
            rules.push(Rule { kind, verbs, names });
        }
        Ok(Profile { ns: ns.to_owned(), node: node.to_owned(), rules })
    }

    /// The enclave at `path`.
    ///
    /// # Errors
    /// [`PolicyError::NoEnclave`] listing the enclaves there are.
    pub fn enclave_at(&self, path: &str) -> Result<&Enclave, PolicyError> {
        self.enclaves.iter().find(|e| e.path == path).ok_or_else(|| {
            let have: Vec<&str> = self.enclaves.iter().map(|e| e.path.as_str()).collect();
            PolicyError::NoEnclave(path.to_owned(), have.join(", "))
        })
    }
}

/// The fully qualified ROS name of `name` in the profile, as sros2 resolves it.
fn fqn(p: &Profile, name: &str) -> String {
    let ns = if p.ns.ends_with('/') { p.ns.clone() } else { format!("{}/", p.ns) };
    if name.starts_with('/') {
        name.to_owned()
    } else if let Some(rest) = name.strip_prefix('~') {
        format!("{ns}{}{rest}", p.node)
    } else {
        format!("{ns}{name}")
    }
}

/// The DDS topics one rule's names stand for: (published, subscribed).
fn dds_topics(kind: Kind, verb: &str, fqn: &str) -> (Vec<String>, Vec<String>) {
    let action = |suffixes: &[&str], prefix: &str| -> Vec<String> {
        suffixes.iter().map(|s| format!("{prefix}{fqn}/_action/{s}")).collect()
    };
    let requests = || action(&["cancel_goalRequest", "get_resultRequest", "send_goalRequest"], "rq");
    let replies = || {
        let mut v = action(&["cancel_goalReply", "get_resultReply", "send_goalReply"], "rr");
        v.extend(action(&["feedback", "status"], "rt"));
        v
    };
    match (kind, verb) {
        (Kind::Topics, "publish") => (vec![format!("rt{fqn}")], vec![]),
        (Kind::Topics, _) => (vec![], vec![format!("rt{fqn}")]),
        (Kind::Services, "request") => (vec![format!("rq{fqn}Request")], vec![format!("rr{fqn}Reply")]),
        (Kind::Services, _) => (vec![format!("rr{fqn}Reply")], vec![format!("rq{fqn}Request")]),
        (Kind::Actions, "call") => (requests(), replies()),
        (Kind::Actions, _) => (replies(), requests()),
    }
}

/// What one grant's rule with one qualifier covers: (published, subscribed).
fn rule_topics(profiles: &[Profile], allow: bool) -> (BTreeSet<String>, BTreeSet<String>) {
    let (mut publish, mut subscribe) = (BTreeSet::new(), BTreeSet::new());
    for p in profiles {
        for r in &p.rules {
            for (verb, a) in &r.verbs {
                if *a != allow {
                    continue;
                }
                for n in &r.names {
                    let (pubs, subs) = dds_topics(r.kind, verb, &fqn(p, n));
                    publish.extend(pubs);
                    subscribe.extend(subs);
                }
            }
        }
    }
    (publish, subscribe)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// `YYYY-MM-DDTHH:MM:SS`, the form of the permissions document's validity.
fn datetime_ok(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() == 19
        && b.iter().enumerate().all(|(i, c)| match i {
            4 | 7 => *c == b'-',
            10 => *c == b'T',
            13 | 16 => *c == b':',
            _ => c.is_ascii_digit(),
        })
}

/// When a permissions document is valid and on which domain.
#[derive(Debug, Clone)]
pub struct Validity {
    /// The ROS domain the rules apply to.
    pub domain: u16,
    /// `YYYY-MM-DDTHH:MM:SS` (UTC).
    pub not_before: String,
    /// `YYYY-MM-DDTHH:MM:SS` (UTC).
    pub not_after: String,
}

/// The unsigned permissions document of `enclave` (what keystore.sh signs
/// into `permissions.p7s`).
///
/// # Errors
/// [`PolicyError::Invalid`] for a validity not in the form
/// `YYYY-MM-DDTHH:MM:SS`.
pub fn permissions_xml(enclave: &Enclave, v: &Validity) -> Result<String, PolicyError> {
    for (what, s) in [("not_before", &v.not_before), ("not_after", &v.not_after)] {
        if !datetime_ok(s) {
            return Err(PolicyError::Invalid { line: 0, what: format!("{what} {s:?} is not YYYY-MM-DDTHH:MM:SS") });
        }
    }
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str("<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd\">\n");
    x.push_str("  <permissions>\n");
    let path = escape(&enclave.path);
    for profiles in &enclave.grants {
        let _ = writeln!(x, "    <grant name=\"{path}\">");
        let _ = writeln!(x, "      <subject_name>CN={path}</subject_name>");
        let _ = writeln!(
            x,
            "      <validity>\n        <not_before>{}</not_before>\n        <not_after>{}</not_after>\n      </validity>",
            v.not_before, v.not_after
        );
        for (allow, tag) in [(false, "deny_rule"), (true, "allow_rule")] {
            let (publish, subscribe) = rule_topics(profiles, allow);
            if publish.is_empty() && subscribe.is_empty() {
                continue;
            }
            let _ =
                writeln!(x, "      <{tag}>\n        <domains>\n          <id>{}</id>\n        </domains>", v.domain);
            for (verb, topics) in [("publish", &publish), ("subscribe", &subscribe)] {
                if topics.is_empty() {
                    continue;
                }
                let _ = writeln!(x, "        <{verb}>\n          <topics>");
                for t in topics {
                    let _ = writeln!(x, "            <topic>{}</topic>", escape(t));
                }
                let _ = writeln!(x, "          </topics>\n        </{verb}>");
            }
            let _ = writeln!(x, "      </{tag}>");
        }
        // The graph's own topic, as sros2 adds it for rmw_fastrtps and
        // rmw_cyclonedds (`allow_ros_discovery_topic`): every node
        // publishes and reads its entities there.
        let _ = writeln!(
            x,
            "      <allow_rule>\n        <domains>\n          <id>{}</id>\n        </domains>\n        \
             <publish>\n          <topics>\n            <topic>ros_discovery_info</topic>\n          </topics>\n        </publish>\n        \
             <subscribe>\n          <topics>\n            <topic>ros_discovery_info</topic>\n          </topics>\n        </subscribe>\n      </allow_rule>",
            v.domain
        );
        x.push_str("      <default>DENY</default>\n    </grant>\n");
    }
    x.push_str("  </permissions>\n</dds>\n");
    Ok(x)
}

/// The governance document `ros2 security create_keystore` writes (sros2's
/// `policy/defaults/dds/governance.xml`) for `domain`: no unauthenticated
/// participants, join access control, discovery and liveliness encrypted,
/// RTPS messages signed, every topic's data and metadata encrypted with
/// read and write access control.
#[must_use]
pub fn governance_xml(domain: u16) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id>{domain}</id>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    )
}

#[cfg(test)]
mod tests;
