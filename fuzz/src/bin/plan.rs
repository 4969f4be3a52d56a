//! AFL harness: trussclimb_fuzz::readers::PlanReaders (any bytes, never a panic).
fn main() {
    let readers = trussclimb_fuzz::readers::PlanReaders::new();
    afl::fuzz!(|data: &[u8]| readers.read(data));
}
