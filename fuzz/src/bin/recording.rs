//! The MCAP reader of `trussclimb replay`: a summary or a `RecordError`, never a panic.
fn main() {
    afl::fuzz!(|data: &[u8]| {
        let _ = trussclimb::record::replay_summary_of(data, std::path::Path::new("fuzz.mcap"));
    });
}
