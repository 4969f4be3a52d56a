//! What a viewer needs from a recording of a real `verify` run: the URDF on
//! `/robot_description` as ROS 2 `std_msgs/msg/String` in CDR, and `/tf` moving exactly the
//! URDF's links, so a viewer that loads the URDF animates it from `/tf` (Foxglove's URDF
//! layer, Rerun's MCAP importer).

use std::collections::BTreeSet;
use std::process::Command;

use foxglove::Decode;
use foxglove::schemas::{FrameTransforms, JointStates};

#[derive(serde::Deserialize)]
struct RosString {
    data: String,
}

#[test]
fn a_recorded_urdf_decodes_from_cdr_and_tf_moves_exactly_its_links() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    for (world, step) in [("paper-5d", "S2"), ("paper-6d", "S1")] {
        let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
            .args(["verify", world, "--step", step, "--record"])
            .arg(&path)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{world} {step}");
        let bytes = std::fs::read(&path).unwrap();
        let (mut urdf, mut children, mut joints) = (None, BTreeSet::new(), BTreeSet::new());
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            match m.channel.topic.as_str() {
                "/robot_description" => {
                    let schema = m.channel.schema.as_ref().unwrap();
                    assert_eq!(schema.name, "std_msgs/msg/String");
                    assert_eq!(schema.encoding, "ros2msg");
                    assert_eq!(m.channel.message_encoding, "cdr");
                    let s: RosString = cdr::deserialize(&m.data).unwrap();
                    urdf = Some(urdf_rs::read_from_string(&s.data).unwrap());
                }
                "/tf" => {
                    for t in FrameTransforms::decode(&m.data[..]).unwrap().transforms {
                        assert_eq!(t.parent_frame_id, "world");
                        children.insert(t.child_frame_id);
                    }
                }
                "/joint_states/actual" => {
                    for j in JointStates::decode(&m.data[..]).unwrap().joints {
                        joints.insert(j.name);
                    }
                }
                _ => {}
            }
        }
        let urdf = urdf.expect("a /robot_description message");
        let links: BTreeSet<String> = urdf.links.iter().map(|l| l.name.clone()).collect();
        assert_eq!(
            children, links,
            "{world}: /tf child frames are the URDF links"
        );
        let moving: BTreeSet<String> = urdf
            .joints
            .iter()
            .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
            .map(|j| j.name.clone())
            .collect();
        assert_eq!(
            joints, moving,
            "{world}: joint states name the URDF's joints"
        );
    }
}
