//! The reader each harness of src/bin fuzzes.
pub mod readers;
