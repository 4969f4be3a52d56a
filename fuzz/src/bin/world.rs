//! The world TOML reader: any bytes give a world or a `WorldError`, never a panic.
fn main() {
    afl::fuzz!(|data: &[u8]| {
        if let Ok(text) = std::str::from_utf8(data) {
            let _ = trussclimb::world::World::from_str(text, "fuzz.toml", std::path::Path::new("."));
        }
    });
}
