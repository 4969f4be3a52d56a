//! The URDF reader and the robot model built from it: a robot or a `RobotError`, never a
//! panic.
fn main() {
    afl::fuzz!(|data: &[u8]| {
        if let Ok(text) = std::str::from_utf8(data) {
            let _ = trussclimb::robot::Robot::from_urdf_str(text, "fuzz.urdf");
        }
    });
}
