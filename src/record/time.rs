//! Simulation time → MCAP log time on a fixed epoch (never wall-clock time).

use super::RecordError;

/// Log time of simulation time 0: 2026-01-01T00:00:00Z in nanoseconds since the Unix epoch.
/// Fixed so that equal runs give byte-identical recordings.
pub const SIM_EPOCH_NS: u64 = 1_767_225_600_000_000_000;

/// Log time (ns since the Unix epoch) of simulation time `time_s`, rounded to the nanosecond.
pub fn log_time_ns(time_s: f64) -> Result<u64, RecordError> {
    // 1e9 s ≈ 31 years of simulation keeps the sum far from u64::MAX.
    if !time_s.is_finite() || !(0.0..=1e9).contains(&time_s) {
        return Err(RecordError::BadTime(time_s));
    }
    Ok(SIM_EPOCH_NS + (time_s * 1e9).round() as u64)
}

/// Simulation time in seconds of a log time; negative before the epoch.
pub fn sim_time_s(log_time_ns: u64) -> f64 {
    (log_time_ns as i128 - SIM_EPOCH_NS as i128) as f64 * 1e-9
}

/// The foxglove timestamp of a log time.
pub(crate) fn timestamp(log_time_ns: u64) -> foxglove::schemas::Timestamp {
    foxglove::schemas::Timestamp::new(
        (log_time_ns / 1_000_000_000) as u32,
        (log_time_ns % 1_000_000_000) as u32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epoch_is_2026_01_01_utc() {
        // 56 years of 365 days plus the 14 leap days 1972..=2024.
        let days = 56 * 365 + 14;
        assert_eq!(SIM_EPOCH_NS, days * 86_400 * 1_000_000_000);
    }

    #[test]
    fn log_time_round_trips_and_rejects_bad_times() {
        for t in [0.0, 0.01, 1.5, 3600.0] {
            let ns = log_time_ns(t).unwrap();
            assert!((sim_time_s(ns) - t).abs() < 1e-9);
            assert_eq!(timestamp(ns).total_nanos(), ns);
        }
        for t in [-1e-3, f64::NAN, f64::INFINITY] {
            assert!(log_time_ns(t).is_err());
        }
    }
}
