//! AFL harness: trussclimb_fuzz::readers::recording (any bytes, never a panic).
fn main() {
    afl::fuzz!(|data: &[u8]| trussclimb_fuzz::readers::recording(data));
}
