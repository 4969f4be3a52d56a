//! The Foxglove layout in recordings/ fits the recording's topic and schema contract.

use std::collections::BTreeSet;

use serde_json::Value;
use trussclimb::record::{schema, topic};

const LAYOUT: &str = include_str!("../recordings/trussclimb.foxglove-layout.json");

/// Panel ids at the leaves of the layout tree.
fn leaves(node: &Value, out: &mut BTreeSet<String>) {
    match node {
        Value::String(id) => {
            out.insert(id.clone());
        }
        Value::Object(split) => {
            leaves(&split["first"], out);
            leaves(&split["second"], out);
        }
        other => panic!("bad layout node {other}"),
    }
}

#[test]
fn layout_panels_exist_and_show_the_recorded_topics() {
    let layout: Value = serde_json::from_str(LAYOUT).unwrap();
    for key in ["configById", "globalVariables", "userNodes", "layout"] {
        assert!(layout.get(key).is_some(), "{key}");
    }
    let configs = layout["configById"].as_object().unwrap();
    let mut ids = BTreeSet::new();
    leaves(&layout["layout"], &mut ids);
    assert_eq!(ids, configs.keys().cloned().collect());
    let three_d = &configs["3D!trussclimb"]["topics"];
    for t in [
        topic::TRUSS,
        topic::ROBOT,
        topic::PLAN_PATH,
        topic::CONTACT_MARKERS,
    ] {
        assert_eq!(three_d[t]["visible"], true, "{t}");
    }
    assert_eq!(configs["RosOut!log"]["topicToRender"], topic::LOG);
    assert_eq!(configs["RawMessages!verdict"]["topicPath"], topic::VERDICT);
}

#[test]
fn every_plot_path_names_a_field_of_its_topics_json_schema() {
    let layout: Value = serde_json::from_str(LAYOUT).unwrap();
    let schemas = [
        (topic::JOINT_STATES, schema::JOINT_STATES_SCHEMA),
        (topic::TRACKING_ERROR, schema::TRACKING_ERROR_SCHEMA),
    ];
    let mut checked = 0;
    for (id, config) in layout["configById"].as_object().unwrap() {
        if !id.starts_with("Plot!") {
            continue;
        }
        for p in config["paths"].as_array().unwrap() {
            let path = p["value"].as_str().unwrap();
            let (topic, field) = path.split_once('.').unwrap();
            let field = field.split('[').next().unwrap();
            let (_, text) = schemas.iter().find(|(t, _)| *t == topic).expect(path);
            let s: Value = serde_json::from_str(text).unwrap();
            let ty = &s["properties"][field]["type"];
            assert!(ty == "number" || ty == "array", "{path}: {ty}");
            checked += 1;
        }
    }
    assert!(checked >= 3);
}
