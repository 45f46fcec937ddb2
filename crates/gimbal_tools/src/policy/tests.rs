use super::*;

const PARAMETERS: &str = r#"
          <topics publish="ALLOW" subscribe="ALLOW"><topic>/parameter_events</topic></topics>
          <services reply="ALLOW" request="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>"#;

/// sros2's `test/policies/talker_listener.policy.xml` with its
/// `common/node.xml` includes written out.
fn talker_listener() -> String {
    let node = format!(
        r#"<topics publish="ALLOW"><topic>rosout</topic></topics>
          <topics subscribe="ALLOW"><topic>/clock</topic></topics>{PARAMETERS}"#
    );
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<policy version="0.2.0">
  <enclaves>
    <enclave path="/talker_listener/talker">
      <profiles>
        <profile ns="/" node="talker">
          {node}
          <topics publish="ALLOW"><topic>chatter</topic></topics>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/talker_listener/listener">
      <profiles>
        <profile ns="/" node="listener">
          {node}
          <topics subscribe="ALLOW"><topic>chatter</topic></topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>"#
    )
}

fn validity() -> Validity {
    Validity { domain: 7, not_before: "2020-05-01T00:00:00".into(), not_after: "2030-05-01T00:00:00".into() }
}

/// (verb, topic) pairs of the document's allow rules (or deny rules).
fn rules(xml: &str, tag: &str) -> BTreeSet<(String, String)> {
    let doc = roxmltree::Document::parse(xml).unwrap();
    let mut out = BTreeSet::new();
    for r in doc.descendants().filter(|n| n.has_tag_name(tag)) {
        for verb in r.children().filter(|n| n.is_element() && n.tag_name().name() != "domains") {
            for t in verb.descendants().filter(|n| n.has_tag_name("topic")) {
                out.insert((verb.tag_name().name().to_owned(), t.text().unwrap().to_owned()));
            }
        }
    }
    out
}

#[test]
fn the_talker_s_permissions_are_those_sros2_makes() {
    let p = Policy::parse(&talker_listener()).unwrap();
    let xml = permissions_xml(p.enclave_at("/talker_listener/talker").unwrap(), &validity()).unwrap();
    // sros2's test/policies/permissions/talker_listener/permissions.xml, the talker's grant.
    let params = [
        "describe_parameters",
        "get_parameter_types",
        "get_parameters",
        "list_parameters",
        "set_parameters",
        "set_parameters_atomically",
    ];
    let mut want = BTreeSet::new();
    for verb in ["publish", "subscribe"] {
        for s in params {
            want.insert((verb.to_owned(), format!("rq/talker/{s}Request")));
            want.insert((verb.to_owned(), format!("rr/talker/{s}Reply")));
        }
        want.insert((verb.to_owned(), "rt/parameter_events".to_owned()));
        want.insert((verb.to_owned(), "ros_discovery_info".to_owned()));
    }
    for t in ["rt/chatter", "rt/rosout"] {
        want.insert(("publish".to_owned(), t.to_owned()));
    }
    want.insert(("subscribe".to_owned(), "rt/clock".to_owned()));
    assert_eq!(rules(&xml, "allow_rule"), want);
    assert!(rules(&xml, "deny_rule").is_empty());
    assert!(xml.contains("<subject_name>CN=/talker_listener/talker</subject_name>"));
    assert!(xml.contains("<id>7</id>") && xml.contains("<default>DENY</default>"));
    assert!(xml.contains("<not_before>2020-05-01T00:00:00</not_before>"));
    // The listener reads the chatter and does not write it.
    let xml = permissions_xml(p.enclave_at("/talker_listener/listener").unwrap(), &validity()).unwrap();
    let allow = rules(&xml, "allow_rule");
    assert!(allow.contains(&("subscribe".into(), "rt/chatter".into())));
    assert!(!allow.contains(&("publish".into(), "rt/chatter".into())));
}

#[test]
fn names_resolve_as_ros_does_and_deny_comes_first() {
    let xml = r#"<policy version="0.2.0"><enclaves><enclave path="/a">
      <profiles><profile ns="/ns" node="n">
        <topics publish="ALLOW" subscribe="DENY"><topic>rel</topic><topic>~/priv</topic><topic>/abs</topic></topics>
        <actions call="ALLOW"><action>go</action></actions>
      </profile></profiles></enclave></enclaves></policy>"#;
    let p = Policy::parse(xml).unwrap();
    let doc = permissions_xml(p.enclave_at("/a").unwrap(), &validity()).unwrap();
    let allow = rules(&doc, "allow_rule");
    for t in ["rt/ns/rel", "rt/ns/n/priv", "rt/abs", "rq/ns/go/_action/send_goalRequest"] {
        assert!(allow.contains(&("publish".into(), t.into())), "{t}");
    }
    assert!(allow.contains(&("subscribe".into(), "rt/ns/go/_action/feedback".into())));
    let deny = rules(&doc, "deny_rule");
    assert!(deny.contains(&("subscribe".into(), "rt/ns/n/priv".into())));
    assert!(doc.find("<deny_rule>").unwrap() < doc.find("<allow_rule>").unwrap());
}

#[test]
fn the_shipped_policy_lets_each_enclave_do_its_part_only() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../params/policy.xml")).unwrap();
    let p = Policy::parse(&text).unwrap();
    let allow = |e: &str| rules(&permissions_xml(p.enclave_at(e).unwrap(), &validity()).unwrap(), "allow_rule");
    let has = |set: &BTreeSet<(String, String)>, verb: &str, t: &str| set.contains(&(verb.to_owned(), t.to_owned()));
    let ctl = allow("/gimbal_controller");
    assert!(has(&ctl, "subscribe", "rt/imu") && has(&ctl, "subscribe", "rt/setpoint/*"));
    assert!(has(&ctl, "publish", "rt/effort") && has(&ctl, "publish", "rr/gimbal_controller/*Reply"));
    assert!(!has(&ctl, "publish", "rt/imu"));
    let sim = allow("/gimbal_sim");
    assert!(
        has(&sim, "publish", "rt/imu") && has(&sim, "subscribe", "rt/effort") && !has(&sim, "publish", "rt/effort")
    );
    let ground = allow("/ground_station");
    assert!(has(&ground, "subscribe", "rt/*") && has(&ground, "publish", "rt/setpoint/*"));
    // Requests only to the controller's ~/point_at action.
    assert!(has(&ground, "publish", "rq/gimbal_controller/point_at/_action/*Request"));
    assert!(!ground.iter().any(|(v, t)| v == "publish"
        && (t == "rt/effort"
            || t == "rt/imu"
            || (t.starts_with("rq") && !t.starts_with("rq/gimbal_controller/point_at/")))));
    let exp = allow("/gimbal_experiment");
    assert!(has(&exp, "publish", "rq/gimbal_controller/*Request") && has(&exp, "subscribe", "rr/gimbal_sim/*Reply"));
    assert!(matches!(p.enclave_at("/nobody"), Err(PolicyError::NoEnclave(..))));
}

fn refused(xml: &str) -> String {
    match Policy::parse(xml) {
        Ok(p) => panic!("accepted: {p:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_bad_policy_is_refused_naming_what_and_where() {
    let wrap = |inner: &str| {
        format!(
            "<policy version=\"0.2.0\"><enclaves><enclave path=\"/a\"><profiles>\n<profile ns=\"/\" node=\"n\">{inner}</profile></profiles></enclave></enclaves></policy>"
        )
    };
    let e = refused(&wrap(r#"<topics publish="allow"><topic>x</topic></topics>"#));
    assert!(e.contains("line 2") && e.contains(r#"publish="allow""#) && e.contains("ALLOW or DENY"), "{e}");
    let e = refused(&wrap(r#"<topics request="ALLOW"><topic>x</topic></topics>"#));
    assert!(e.contains("unknown attribute request"), "{e}");
    let e = refused(&wrap(r#"<topics publish="ALLOW"><service>x</service></topics>"#));
    assert!(e.contains("<service> inside <topics>"), "{e}");
    let e = refused(&wrap(r#"<topics publish="ALLOW"><topic>bad name</topic></topics>"#));
    assert!(e.contains("not a ROS name"), "{e}");
    let e = refused(&wrap(r#"<topics publish="ALLOW"><topic></topic></topics>"#));
    assert!(e.contains("not a ROS name"), "{e}");
    let e = refused(&wrap(r#"<topics publish="ALLOW"><topic>a~b</topic></topics>"#));
    assert!(e.contains("not a ROS name"), "{e}");
    let e = refused(&wrap(r#"<topics><topic>x</topic></topics>"#));
    assert!(e.contains("qualifies nothing"), "{e}");
    let e = refused(&wrap(r#"<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="common/node.xml"/>"#));
    assert!(e.contains("xi:include"), "{e}");
    let e = refused(&wrap("<params/>"));
    assert!(e.contains("<params> inside <profile>"), "{e}");
    let e = refused(r#"<policy><enclaves><enclave path="a/b"><profiles/></enclave></enclaves></policy>"#);
    assert!(e.contains(r#"path="a/b""#), "{e}");
    let e = refused("<policy><enclaves></enclaves></policy>");
    assert!(e.contains("no <enclave>"), "{e}");
    let e = refused("<policy><enclaves>");
    assert!(e.contains("not well-formed"), "{e}");
    let twice = r#"<policy><enclaves><enclave path="/a"><profiles><profile ns="/" node="n"><topics publish="ALLOW"><topic>x</topic></topics></profile></profiles></enclave>
        <enclave path="/a"><profiles><profile ns="/" node="n"><topics publish="ALLOW"><topic>x</topic></topics></profile></profiles></enclave></enclaves></policy>"#;
    assert!(refused(twice).contains("given twice"));
    let p = Policy::parse(&talker_listener()).unwrap();
    let bad = Validity { not_after: "2030-05-01".into(), ..validity() };
    let e = permissions_xml(&p.enclaves[0], &bad).unwrap_err().to_string();
    assert!(e.contains("not_after") && e.contains("2030-05-01"), "{e}");
}

#[test]
fn the_governance_document_is_sros2_s_default_for_the_domain() {
    let g = governance_xml(42);
    let doc = roxmltree::Document::parse(&g).unwrap();
    let text = |tag: &str| doc.descendants().find(|n| n.has_tag_name(tag)).and_then(|n| n.text()).unwrap().to_owned();
    assert_eq!(text("id"), "42");
    assert_eq!(text("allow_unauthenticated_participants"), "false");
    assert_eq!(text("data_protection_kind"), "ENCRYPT");
    assert_eq!(text("rtps_protection_kind"), "SIGN");
}
