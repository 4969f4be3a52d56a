//! The planner's collision model (paper, "Collision detection"): segment–segment distance,
//! the workspace-sphere pole filter (eq. 12) and the state validity checker (Algorithm 1).
pub mod advance;
pub mod checker;
pub mod coherent;
pub mod segment;
pub mod sphere_clip;
pub mod structural;
pub mod validity;

pub use checker::{Checker, DEFAULT_MARGIN, Hit};
pub use coherent::{CoherentChecker, DEFAULT_HEADROOM};
